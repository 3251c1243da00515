"""Test-wide setup: keep every DDS participant on this machine, on a domain of this run.

Set before any test imports rclpy: discovery limited to localhost, a per-run domain id, the
project's shared-memory + loopback Fast DDS profile. Nothing is taken from the caller's shell.
"""
import os
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['ROS_DOMAIN_ID'] = str(50 + os.getpid() % 150)
os.environ['FASTRTPS_DEFAULT_PROFILES_FILE'] = str(ROOT / 'config' / 'fastdds_localhost.xml')
os.environ['RMW_IMPLEMENTATION'] = 'rmw_fastrtps_cpp'
os.environ.pop('ROS_LOCALHOST_ONLY', None)
