"""The detector node's BLAS setting (grasp_vision.threads), in a process of its own."""
import subprocess
import sys

CHECK = """
from threadpoolctl import threadpool_info
from grasp_vision.threads import single_threaded_blas
import numpy
assert single_threaded_blas()
blas = [library for library in threadpool_info() if library['user_api'] == 'blas']
assert blas and all(library['num_threads'] == 1 for library in blas), blas
a = numpy.ones((300, 300))
assert float((a @ a)[0, 0]) == 300.0
print('one thread')
"""


def test_single_threaded_blas_limits_every_blas_library_to_one_thread():
    done = subprocess.run([sys.executable, '-c', CHECK], capture_output=True, text=True,
                          timeout=60, check=False,
                          env={'OPENBLAS_NUM_THREADS': '4', 'PATH': '/usr/bin:/bin'})
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == 'one thread'
