"""ament_python build of the grasp_vision package (three Python sub-packages, three nodes)."""
from glob import glob

from setuptools import setup

PACKAGE = 'grasp_vision'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=['grasp_vision', 'grasp_executor', 'sim_bridge'],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + PACKAGE + '/config/objects', glob('config/objects/*.json')),
        ('share/' + PACKAGE + '/urdf', glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='grasp_vision maintainers',
    maintainer_email='maintainers@users.noreply.github.com',
    description='Vision-based robust three-finger grasps on unknown planar objects.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'detector = grasp_vision.node:main',
            'detect_image = grasp_vision.cli:main',
            'sim_bridge = sim_bridge.node:main',
            'plan_capture = sim_bridge.plan_capture:main',
            'planner = grasp_executor.node:main',
            'run_trials = sim_bridge.trials:main',
            'grasp_tool = grasp_executor.grasp_tool:main',
        ],
    },
)
