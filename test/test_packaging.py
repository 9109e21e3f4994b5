"""The ament_python packaging: what `ros2 run` / `ros2 launch` need ends up installed.

Installs a copy of the package into a temporary prefix the two ways it is installed for real:
a wheel with pip (pip install .) and `setup.py install` as colcon does, and checks the layout.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

PKG = 'sportscal_ros'
REQUIRED_EXEC_DEPENDS = {'rclpy', 'sensor_msgs', 'geometry_msgs', 'std_msgs', 'diagnostic_msgs',
                         'python3-numpy', 'python3-opencv', 'launch', 'launch_ros',
                         'ament_index_python', 'python3-yaml'}
# Imported module -> package.xml dependency: a rosdep key, or 'pip:<name>' for the packages
# package.xml lists as pip-only. ROS packages (rclpy, *_msgs ...) are their own key.
MODULE_KEYS = {
    'numpy': 'python3-numpy', 'cv2': 'python3-opencv', 'yaml': 'python3-yaml',
    'tqdm': 'python3-tqdm', 'pytest': 'python3-pytest',
    'torch': 'pip:torch', 'numba': 'pip:numba', 'mcap': 'pip:mcap', 'rosbags': 'pip:rosbags',
    # rosbags' own dependencies (its zstd and lz4 chunk codecs)
    'backports': 'pip:rosbags', 'lz4': 'pip:rosbags',
}
NEWER_STDLIB = {'compression'}  # Python 3.14's stdlib (compression.zstd), guarded by version
CODE = ('sportscal_core', 'sportscal_ros', 'launch')
# What setup.py needs to build; copied so the build never writes into the working tree.
SOURCES = ['setup.py', 'setup.cfg', 'package.xml', 'resource', 'config', 'launch',
           'sportscal_core', 'sportscal_ros']


def _site_packages(prefix: Path) -> Path:
    return prefix / 'lib' / f'python{sys.version_info[0]}.{sys.version_info[1]}' / 'site-packages'


@pytest.fixture(scope='module')
def source_copy(repo_root, tmp_path_factory) -> Path:
    dst = tmp_path_factory.mktemp('src') / 'sportscal'
    dst.mkdir()
    ignore = shutil.ignore_patterns('__pycache__', '*.pyc', '*.egg-info', 'build')
    for name in SOURCES:
        src = repo_root / name
        if src.is_dir():
            shutil.copytree(src, dst / name, ignore=ignore)
        elif src.is_file():
            shutil.copy2(src, dst / name)
    return dst


def _run(cmd, cwd, timeout=120, env=None):
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, (
        f'{" ".join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}')
    return proc


@pytest.fixture(scope='module')
def pip_prefix(source_copy, tmp_path_factory) -> Path:
    """`pip install .` (a wheel) into a fresh prefix, as a user of the venv would."""
    prefix = tmp_path_factory.mktemp('pip_prefix')
    before = _installed_here()
    # --ignore-installed: without it, pip "upgrades" by first uninstalling the sportscal_ros
    # of the running venv (the editable install from setup_env.sh), --prefix or not.
    _run([sys.executable, '-m', 'pip', 'install', '--quiet', '--no-deps', '--no-build-isolation',
          '--no-cache-dir', '--ignore-installed', '--no-warn-script-location',
          '--prefix', str(prefix), '.'], cwd=source_copy)
    assert _installed_here() == before, 'pip --prefix touched the running environment'
    return prefix


def _installed_here():
    """Where the running environment has sportscal_ros installed (None if it has not)."""
    from importlib import metadata

    try:
        dist = metadata.distribution(PKG)
    except metadata.PackageNotFoundError:
        return None
    return str(dist.locate_file(''))


@pytest.fixture(scope='module')
def colcon_prefix(source_copy, tmp_path_factory) -> Path:
    """`setup.py install` as colcon's ament_python build runs it (honours setup.cfg)."""
    prefix = tmp_path_factory.mktemp('colcon_prefix')
    build = tmp_path_factory.mktemp('colcon_build')
    _run([sys.executable, 'setup.py', '--quiet', 'egg_info', '--egg-base', str(build),
          'build', '--build-base', str(build / 'build'),
          'install', '--prefix', str(prefix), '--record', str(build / 'record.txt'),
          '--single-version-externally-managed'], cwd=source_copy)
    return prefix


def _ros2_run_lookup(prefix: Path, executable: str) -> Path:
    """What `ros2 run sportscal_ros <executable>` does: ament index -> <prefix>/lib/<pkg>/<exe>."""
    from ament_index_python.packages import get_package_prefix

    old = os.environ.get('AMENT_PREFIX_PATH')
    os.environ['AMENT_PREFIX_PATH'] = str(prefix)
    try:
        found = Path(get_package_prefix(PKG))
    finally:
        if old is None:
            del os.environ['AMENT_PREFIX_PATH']
        else:
            os.environ['AMENT_PREFIX_PATH'] = old
    assert found == prefix
    path = found / 'lib' / PKG / executable
    assert path.is_file(), f'{path} missing: `ros2 run {PKG} {executable}` would fail'
    assert os.access(path, os.X_OK), f'{path} is not executable'
    return path


def _check_share(prefix: Path):
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PKG
    assert marker.is_file(), 'ament index marker not installed'
    assert (prefix / 'share' / PKG / 'package.xml').is_file()
    assert (prefix / 'share' / PKG / 'config' / 'fastdds_shm.xml').is_file()


# ---------------------------------------------------------------- package.xml / requirements


def test_package_xml(repo_root):
    root = ET.parse(repo_root / 'package.xml').getroot()
    assert root.tag == 'package' and root.get('format') == '3'
    assert root.findtext('name') == PKG
    assert re.fullmatch(r'\d+\.\d+\.\d+', root.findtext('version'))
    assert root.findtext('license') == 'Apache-2.0'
    assert root.find('maintainer') is not None and root.find('maintainer').get('email')
    assert root.findtext('export/build_type') == 'ament_python'
    exec_depends = {e.text for e in root.findall('exec_depend')}
    exec_depends |= {e.text for e in root.findall('depend')}
    missing = REQUIRED_EXEC_DEPENDS - exec_depends
    assert not missing, f'package.xml lacks exec_depend on {sorted(missing)}'


def _imported_modules(folder: Path) -> dict[str, set[str]]:
    """Top-level third-party modules imported by the .py files under ``folder`` -> files."""
    import ast

    found: dict[str, set[str]] = {}
    for path in sorted(folder.rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                local = (folder / f'{top}.py').is_file()  # e.g. test/ros_helpers.py
                if top not in sys.stdlib_module_names and top not in NEWER_STDLIB and not local \
                        and top not in ('sportscal_core', 'sportscal_ros'):
                    found.setdefault(top, set()).add(str(path.relative_to(folder.parent)))
    return found


def _is_ros_package(module: str) -> bool:
    return module in ('rclpy', 'launch', 'launch_ros', 'ament_index_python') \
        or module.endswith(('_msgs', '_interfaces'))


def _declared_dependencies(repo_root: Path) -> tuple[set[str], set[str]]:
    """(exec_depend keys plus 'pip:<name>' of package.xml's pip lines, test_depend keys)."""
    parser = ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))
    root = ET.parse(repo_root / 'package.xml', parser).getroot()
    run = {e.text for e in root.findall('exec_depend')} | {e.text for e in root.findall('depend')}
    for comment in root.iter(ET.Comment):
        run |= {f'pip:{m}' for m in re.findall(r'^\s*pip: ([\w.-]+)', comment.text, re.M)}
    return run, {e.text for e in root.findall('test_depend')}


def test_every_import_is_declared_in_package_xml(repo_root):
    """Each third-party module the package (and its tests) imports has its package.xml entry,
    each pip-only one is pinned in requirements.txt, and package.xml lists nothing unused."""
    run, test = _declared_dependencies(repo_root)
    used_run, used_test, problems = set(), set(), []
    for folders, declared, used in ((CODE, run, used_run), (('test',), run | test, used_test)):
        for folder in folders:
            for module, files in sorted(_imported_modules(repo_root / folder).items()):
                key = module if _is_ros_package(module) else MODULE_KEYS.get(module)
                if key is None:
                    problems.append(f'{module} ({sorted(files)[0]}): no package.xml key known; '
                                    f'add it to package.xml and MODULE_KEYS')
                elif key not in declared:
                    problems.append(f'{module} ({sorted(files)[0]}): package.xml lacks {key}')
                used.add(key)
    assert not problems, '\n'.join(problems)
    assert run - used_run == set(), f'package.xml exec_depends nothing imports: {run - used_run}'
    assert test - used_test == set(), f'unused test_depends: {test - used_test}'
    pins = (repo_root / 'requirements.txt').read_text()
    for key in sorted(k for k in run if k.startswith('pip:')):
        assert re.search(rf'^{re.escape(key[4:])}==', pins, re.M), f'{key} not pinned'


def test_setup_cfg_sends_scripts_to_lib(repo_root):
    import configparser

    cfg = configparser.ConfigParser()
    cfg.read(repo_root / 'setup.cfg')
    assert cfg['develop']['script_dir'] == '$base/lib/sportscal_ros'
    assert cfg['install']['install_scripts'] == '$base/lib/sportscal_ros'
    assert (repo_root / 'resource' / PKG).is_file()


def test_requirements_pins(repo_root):
    reqs = {}
    for line in (repo_root / 'requirements.txt').read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if line:
            name = re.split(r'[\[<>=!~ ;]', line, maxsplit=1)[0].lower()
            reqs[name] = line
    # An open torch requirement makes pip fetch a multi-GB CUDA build.
    assert reqs['torch'].replace(' ', '') == 'torch==2.13.0'
    # opencv-python-headless 5.x has no cv2.HOGDescriptor.
    m = re.search(r'==\s*(\d+)\.', reqs['opencv-python-headless'])
    assert (m and int(m.group(1)) < 5) or '<5' in reqs['opencv-python-headless'].replace(' ', '')
    assert 'opencv-python' not in reqs  # the GUI build would shadow the headless one
    assert reqs['ros-jazzy-rclpy'].startswith('ros-jazzy-rclpy[fastrtps]')
    assert 'ros-jazzy-common-interfaces' in reqs


# ---------------------------------------------------------------- pip (wheel) install


def test_pip_install_layout(pip_prefix):
    _check_share(pip_prefix)
    assert (pip_prefix / 'bin' / 'sportscal').is_file(), 'pip writes console scripts to bin/'
    shim = _ros2_run_lookup(pip_prefix, 'sportscal')
    text = shim.read_text()
    assert text.startswith('#!/bin/sh') and '../../bin/sportscal' in text
    site = _site_packages(pip_prefix)
    assert (site / 'sportscal_ros' / 'dds_profile.py').is_file()
    assert (site / 'sportscal_ros' / 'image_conversion.py').is_file()


ROS_EXECUTABLES = ('detector', 'calibrator', 'sportscal-bringup', 'sportscal-bag',
                   'sportscal-main-job', 'sportscal-live-source')


def _check_ros_files(prefix: Path):
    share = prefix / 'share' / PKG
    assert (share / 'config' / 'sportscal.yaml').is_file(), 'parameter file not installed'
    assert (share / 'launch' / 'sportscal.launch.py').is_file(), 'launch file not installed'


def test_pip_install_ros_executables(pip_prefix):
    """`ros2 run sportscal_ros detector|calibrator|...` and `ros2 launch` find their files."""
    _check_ros_files(pip_prefix)
    for exe in ROS_EXECUTABLES:
        assert (pip_prefix / 'bin' / exe).is_file(), f'bin/{exe} missing'
        shim = _ros2_run_lookup(pip_prefix, exe)
        assert f'../../bin/{exe}' in shim.read_text()


def test_colcon_style_ros_executables(colcon_prefix):
    _check_ros_files(colcon_prefix)
    for exe in ROS_EXECUTABLES:
        script = _ros2_run_lookup(colcon_prefix, exe)
        assert 'console_scripts' in script.read_text()


def test_wheel_ships_every_file_of_the_packages(pip_prefix, source_copy):
    """Data inside sportscal_core/ (templates, priors, models, the demo sample) must be in
    setup.py's package_data, or the package works from the source tree only."""
    site = _site_packages(pip_prefix)
    missing = []
    for package in ('sportscal_core', 'sportscal_ros'):
        for path in sorted((source_copy / package).rglob('*')):
            rel = path.relative_to(source_copy)
            if path.is_file() and '__pycache__' not in rel.parts and not (site / rel).is_file():
                missing.append(str(rel))
    assert not missing, f'not installed (add them to package_data in setup.py): {missing}'


def test_pip_lib_shim_runs_the_console_script(pip_prefix, tmp_path):
    """lib/sportscal_ros/sportscal must hand over to bin/sportscal with its arguments."""
    # Replace bin/sportscal in a copy of the prefix by a probe: no dependency on cli.py.
    prefix = tmp_path / 'prefix'
    shutil.copytree(pip_prefix / 'lib' / PKG, prefix / 'lib' / PKG)
    (prefix / 'bin').mkdir()
    probe = prefix / 'bin' / 'sportscal'
    probe.write_text('#!/bin/sh\necho "probe:$*"\n')
    probe.chmod(0o755)
    out = subprocess.run([str(prefix / 'lib' / PKG / 'sportscal'), 'a b', '--c'],
                         capture_output=True, text=True, timeout=30)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'probe:a b --c'


def test_installed_package_finds_the_dds_profile(pip_prefix, tmp_path):
    """dds_profile resolves share/sportscal_ros/config/ when imported from an installed copy."""
    env = dict(os.environ)
    env['PYTHONPATH'] = str(_site_packages(pip_prefix))
    for var in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE',
                'AMENT_PREFIX_PATH'):
        env.pop(var, None)
    code = ('import os, sportscal_ros.dds_profile as d; print(d.__file__); '
            'print(d.ensure_fastdds_profile()); print(os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"])')
    proc = _run([sys.executable, '-c', code], cwd=tmp_path, env=env, timeout=60)
    module, returned, env_value = proc.stdout.split()
    assert Path(module).is_relative_to(pip_prefix)
    expected = pip_prefix / 'share' / PKG / 'config' / 'fastdds_shm.xml'
    assert Path(returned) == expected and Path(env_value) == expected


def test_installed_cli_when_present(pip_prefix, repo_root):
    """Once cli.py exists, the installed lib/ entry actually starts the CLI."""
    core = repo_root / 'sportscal_core'
    if not ((core / 'cli.py').is_file() or (core / 'cli' / '__init__.py').is_file()):
        pytest.skip('sportscal_core.cli not written yet')
    env = dict(os.environ)
    env['PYTHONPATH'] = str(_site_packages(pip_prefix))
    proc = subprocess.run([str(pip_prefix / 'lib' / PKG / 'sportscal'), '--help'],
                          capture_output=True, text=True, timeout=60, env=env)
    assert proc.returncode == 0, proc.stderr
    assert 'sportscal' in proc.stdout


# ---------------------------------------------------------------- colcon-style install


def test_colcon_style_install_layout(colcon_prefix):
    _check_share(colcon_prefix)
    script = _ros2_run_lookup(colcon_prefix, 'sportscal')
    text = script.read_text()
    assert text.startswith('#!') and 'python' in text.splitlines()[0]
    assert 'console_scripts' in text and 'sportscal' in text  # setuptools' entry-point script
    assert not (colcon_prefix / 'bin' / 'sportscal').exists()
