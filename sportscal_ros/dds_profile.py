"""Point Fast DDS at sportscal's shared-memory profile (config/fastdds_shm.xml).

Multi-MB camera frames need bigger shared-memory segments than Fast DDS' default; see the
comment in config/fastdds_shm.xml and ../shared/DESIGN.md. Fast DDS reads the profile file
when the process creates its first DDS participant, so call :func:`ensure_fastdds_profile`
before ``rclpy.init()`` (or pass its environment to a child process)::

    from sportscal_ros.dds_profile import ensure_fastdds_profile
    ensure_fastdds_profile()
    rclpy.init(args=args)

There is one copy of the profile: ``config/fastdds_shm.xml`` in the source tree, installed
by setup.py's data_files as ``<prefix>/share/sportscal_ros/config/fastdds_shm.xml``. This
module finds it in either place.

Transport limit: a message larger than the profile's shared-memory segment usually does not
arrive (Fast DDS drops it without an error on the publishing side). :func:`largest_message_bytes`
reads the limit from the profile in effect (the one place it is stated: 128 MiB, so raw bgr8
frames up to 7680x4320 and mono8 edge images up to 8192x8192); :func:`transport_loss_callbacks`
gives a subscription the middleware's message-lost event, so a frame lost that way is counted and
logged where it was expected.
"""

from __future__ import annotations

import getpass
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Callable, Iterator, MutableMapping

PROFILE_FILENAME = 'fastdds_shm.xml'
PACKAGE_NAME = 'sportscal_ros'

# Fast DDS 2.x (ROS 2 Jazzy) reads FASTRTPS_DEFAULT_PROFILES_FILE; Fast DDS 3.x reads
# FASTDDS_DEFAULT_PROFILES_FILE. We set both, and respect either if the user set it.
PROFILE_ENV_VARS = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')
# Files Fast DDS loads from the working directory when no variable is set.
CWD_PROFILE_FILES = ('DEFAULT_FASTRTPS_PROFILES.xml', 'DEFAULT_FASTDDS_PROFILES.xml')
_NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
SEGMENT_MARGIN_BYTES = 64 * 1024
"""Room a message leaves in the segment for the RTPS headers (measured: ~8 KiB is enough)."""


def _candidate_paths() -> Iterator[Path]:
    here = Path(__file__).resolve().parent
    # 1. Source tree (also an editable install): <repo>/sportscal_ros/ -> <repo>/config/.
    yield here.parent / 'config' / PROFILE_FILENAME
    # 2. Installed next to this module: <prefix>/lib/pythonX.Y/site-packages/sportscal_ros/
    #    -> <prefix>/share/sportscal_ros/config/ (venv, --prefix, --user, colcon install/).
    if len(here.parents) >= 4:
        yield here.parents[3] / 'share' / PACKAGE_NAME / 'config' / PROFILE_FILENAME
    # 3. The running interpreter's prefix (a venv the package was pip-installed into).
    yield Path(sys.prefix) / 'share' / PACKAGE_NAME / 'config' / PROFILE_FILENAME
    # 4. Any ament prefix that has the package (sourced ROS workspaces).
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            yield Path(prefix) / 'share' / PACKAGE_NAME / 'config' / PROFILE_FILENAME


def packaged_profile_path() -> str | None:
    """Absolute path of the shipped Fast DDS profile, or None if it cannot be found."""
    for path in _candidate_paths():
        if path.is_file():
            return str(path)
    return None


def user_profile(environ: MutableMapping[str, str] = os.environ,
                 cwd: str | os.PathLike | None = None) -> str | None:
    """The Fast DDS profile the user chose (environment variable or working-directory file)."""
    for var in PROFILE_ENV_VARS:
        if environ.get(var):
            return environ[var]
    directory = Path(cwd) if cwd is not None else Path.cwd()
    for name in CWD_PROFILE_FILES:
        if (directory / name).is_file():
            return str(directory / name)
    return None


def ensure_fastdds_profile(environ: MutableMapping[str, str] = os.environ,
                           cwd: str | os.PathLike | None = None,
                           segment_bytes: int | None = None) -> str | None:
    """Make Fast DDS use sportscal's SHM profile unless the user configured one.

    If ``FASTRTPS_DEFAULT_PROFILES_FILE`` or ``FASTDDS_DEFAULT_PROFILES_FILE`` is set
    (non-empty) to another profile than the packaged one, or a
    ``DEFAULT_FASTRTPS_PROFILES.xml``/``DEFAULT_FASTDDS_PROFILES.xml`` is in the working
    directory (``cwd``, default the process's), ``environ`` is left alone. Otherwise both
    variables are set to the packaged profile, or with ``segment_bytes`` to a copy of it whose
    shared-memory segment has that size (:func:`profile_with_segment`): a process that only
    publishes small messages need not hold the whole 128 MiB (a participant's segment carries
    what it sends; what it receives lies in the senders' segments).

    Returns the path of the profile now in effect (the user's or ours), or None when the user
    set none and the packaged file cannot be found (Fast DDS then runs with its defaults).
    Where the copy cannot be written, the packaged profile is used (a warning on stderr).
    """
    chosen = user_profile(environ, cwd)
    packaged = packaged_profile_path()
    if chosen is not None and (packaged is None or not _same_file(chosen, packaged)):
        return chosen
    if packaged is None:
        return None
    path = packaged
    if segment_bytes is not None:
        try:
            path = profile_with_segment(packaged, segment_bytes)
        except OSError as exc:  # no writable temporary folder: the packaged segment, then
            print(f'sportscal: cannot write a profile with a {segment_bytes}-byte segment '
                  f'({exc}); using {packaged}', file=sys.stderr)
    for var in PROFILE_ENV_VARS:
        environ[var] = path
    return path


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _user_id() -> str:
    """This process's uid (a container's may have no user name), else the user name."""
    return str(os.getuid()) if hasattr(os, 'getuid') else getpass.getuser()


def profile_with_segment(profile: str | os.PathLike, segment_bytes: int,
                         folder: str | os.PathLike | None = None) -> str:
    """A copy of ``profile`` whose SHM transport has a ``segment_bytes`` segment, written
    into ``folder`` (default: ``sportscal-<uid>`` in the temporary directory, the user
    name where there are no uids); its path.
    ValueError if the profile has no SHM transport."""
    tree = ET.parse(profile)
    sizes = [d.find(f'{_NS}segment_size')
             for d in tree.getroot().iter(f'{_NS}transport_descriptor')
             if (d.findtext(f'{_NS}type') or '').strip() == 'SHM']
    if not sizes or sizes[0] is None:
        raise ValueError(f'{profile}: no SHM transport with a segment_size')
    sizes[0].text = str(int(segment_bytes))
    out = Path(folder) if folder is not None else \
        Path(tempfile.gettempdir()) / f'sportscal-{_user_id()}'
    out.mkdir(parents=True, exist_ok=True)
    path = out / f'{Path(profile).stem}_{int(segment_bytes)}.xml'
    ET.register_namespace('', _NS.strip('{}'))
    tmp = path.with_suffix(f'.{os.getpid()}.tmp')
    tree.write(tmp, encoding='UTF-8', xml_declaration=True)
    os.replace(tmp, path)
    return str(path)


def largest_message_bytes(profile: str | os.PathLike | None) -> int | None:
    """Largest serialized message (bytes) the profile's shared-memory transport carries: its
    SHM ``segment_size`` less :data:`SEGMENT_MARGIN_BYTES`. None when the profile is None,
    unreadable or has no SHM transport with a segment size (the limit is then unknown)."""
    if profile is None:
        return None
    try:
        root = ET.parse(profile).getroot()
    except (OSError, ET.ParseError):
        return None
    for desc in root.iter(f'{_NS}transport_descriptor'):
        if (desc.findtext(f'{_NS}type') or '').strip() == 'SHM':
            size = (desc.findtext(f'{_NS}segment_size') or '').strip()
            if size.isdigit():
                return int(size) - SEGMENT_MARGIN_BYTES
    return None


def transport_loss_callbacks(on_lost: Callable[[int], None]):
    """``event_callbacks`` for ``create_subscription``: ``on_lost(n)`` with the number of
    messages the middleware reports lost before delivery (too large for the transport, or
    dropped on the way), as they are reported."""
    from rclpy.event_handler import SubscriptionEventCallbacks
    return SubscriptionEventCallbacks(
        message_lost=lambda info: on_lost(int(info.total_count_change)))
