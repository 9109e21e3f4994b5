"""Shared pytest fixtures for sportscal. Keep test-specific helpers in the test modules."""

from __future__ import annotations

import itertools
import os
import random
import sys
import tempfile
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent

# Test the working tree, whatever copy of the package the venv has installed.
if str(REPO_ROOT) not in sys.path:
    sys.path.insert(0, str(REPO_ROOT))

# rclpy refuses to start without somewhere to write logs (HOME or ROS_LOG_DIR).
if not os.environ.get('ROS_LOG_DIR') and not os.environ.get('HOME'):
    os.environ['ROS_LOG_DIR'] = tempfile.mkdtemp(prefix='sportscal-ros-log-')
# DDS discovery stays on this machine (no multicast out of eth0) unless the caller chose.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

# Domain ids for subprocess tests: 1..101 keeps Fast DDS' ports below the ephemeral range.
# A random start makes collisions with other test runs on this machine unlikely.
_DOMAIN_START = random.Random(os.getpid()).randrange(101)
_DOMAIN_IDS = (1 + (_DOMAIN_START + i) % 101 for i in itertools.count())


@pytest.fixture(scope='session')
def repo_root() -> Path:
    """The repository root (the folder holding setup.py)."""
    return REPO_ROOT


@pytest.fixture(scope='session')
def shared_data_dir(repo_root) -> Path:
    """../shared/data beside the repository (WorldCup data ...); skips the test if missing."""
    path = repo_root.parent / 'shared' / 'data'
    if not path.is_dir():
        pytest.skip(f'shared data not found at {path}')
    return path


@pytest.fixture
def ros_env(tmp_path) -> dict:
    """Environment for a ROS subprocess started by a test: its own ROS_DOMAIN_ID (differs from
    this process's), ROS_LOG_DIR under tmp_path, discovery limited to localhost."""
    own = os.environ.get('ROS_DOMAIN_ID')
    domain = next(_DOMAIN_IDS)
    if own is not None and str(domain) == own:
        domain = next(_DOMAIN_IDS)
    env = dict(os.environ)
    log_dir = tmp_path / 'ros_log'
    log_dir.mkdir(exist_ok=True)
    env.update({
        'ROS_DOMAIN_ID': str(domain),
        'ROS_LOG_DIR': str(log_dir),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'PYTHONUNBUFFERED': '1',
    })
    return env


@pytest.fixture(scope="session")
def prior():
    """The bundled WorldCup soccer venue prior."""
    from sportscal_core.prior import load_prior
    return load_prior("worldcup")


@pytest.fixture(scope="session")
def template():
    """The default soccer field template."""
    from sportscal_core.fields import load_template
    return load_template("soccer")
