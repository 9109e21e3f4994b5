"""Every command line printed in README.md, msg_docs/, the config/ comments and the launch file
docstring is valid: its options exist (``--help`` level) and, where it is written out in full,
it parses; its ``-p`` parameters are declared by the node; its launch arguments are declared;
the files it names exist."""
from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = [REPO / "README.md", *sorted((REPO / "msg_docs").glob("*.md"))]
COMMENTED = [*sorted((REPO / "config").glob("*.yaml")), *sorted((REPO / "launch").glob("*.py"))]
NODE_SOURCES = {"detector": REPO / "sportscal_ros" / "detector_node.py",
                "calibrator": REPO / "sportscal_ros" / "calibrator_node.py"}
COMMON = REPO / "sportscal_ros" / "node_common.py"
ARGPARSE = {"sportscal": "sportscal_core.cli", "sportscal-bag": "sportscal_ros.cli",
            "sportscal-bringup": "sportscal_ros.bringup"}
"""Console scripts whose ``build_parser()`` parses in this process; HELP_CHECKED ones are
checked against their ``--help``."""
HELP_CHECKED = ("sportscal-main-job", "sportscal-live-source")
PROGRAMS = (*ARGPARSE, "detector", "calibrator", "ros2", "bash", *HELP_CHECKED)
SYNOPSIS = re.compile(r"[\[\]|]|\.\.\.|\b[A-Z][A-Z0-9_]*\b")
"""Optional parts, alternatives, repetitions or a metavar: a synopsis, not a command."""


def _lines_of(path: Path) -> list[tuple[str, bool]]:
    """(command line, written out) of a file: fenced code lines and the examples in comments
    are written out (they must parse in full); inline code spans may be a mention (``sportscal
    calibrate``) or a synopsis: their subcommand and options must exist."""
    text = path.read_text().replace("\\\n", " ")
    found: list[tuple[str, bool]] = []
    if path.suffix == ".md":
        found += [(line, True) for block in re.findall(r"^```[a-z]*\n(.*?)^```", text,
                                                       re.S | re.M)
                  for line in block.splitlines()]
        prose = re.sub(r"```.*?```", "", text, flags=re.S)
        found += [(span, False) for span in re.findall(r"`([^`\n]+)`", prose)]
    elif path.suffix == ".yaml":
        found += [(line.lstrip("# "), True) for line in text.splitlines()
                  if line.startswith("#   ")]
    else:  # a launch file: the usage lines of its docstring
        found += [(line.strip(), True) for line in text.splitlines()
                  if re.match(r"^ {4}ros2 launch ", line)]
    out = []
    for line, full in found:
        line = line.replace("\\|", "|").split(" # ")[0].strip().rstrip("&").strip()
        line = re.sub(r"^(\.venv/bin/|\$ )", "", line)
        words = line.split()
        if not words or words[0] not in PROGRAMS:
            continue
        if words[0] in NODE_SOURCES and "--ros-args" not in words:
            continue  # "the calibrator reads ...": prose
        out.append((line, full))
    return out


def documented_commands() -> list[tuple[str, str, bool]]:
    return [(f"{p.relative_to(REPO)}: {c}", c, full) for p in DOCS + COMMENTED
            for c, full in _lines_of(p)]


def _declared_parameters(node: str) -> set[str]:
    names = set(re.findall(r'declare\(\s*self,\s*"(\w+)"', NODE_SOURCES[node].read_text()))
    names |= set(re.findall(r'^DIAGNOSTICS_PERIOD = "(\w+)"', COMMON.read_text(), re.M))
    return names | {"use_sim_time"}


def _launch_arguments() -> set[str]:
    return set(re.findall(r"DeclareLaunchArgument\(\s*'(\w+)'",
                          (REPO / "launch" / "sportscal.launch.py").read_text()))


def _console_scripts() -> dict[str, str]:
    """Console script -> its module (setup.py)."""
    return dict(re.findall(r"'([\w-]+) = ([\w.]+):main'", (REPO / "setup.py").read_text()))


def _check_ros_args(node_names: list[str], args: list[str]) -> None:
    """``--ros-args`` part: ``-p`` names declared by one of the nodes, files present."""
    declared = set().union(*(_declared_parameters(n) for n in node_names))
    it = iter(args)
    for arg in it:
        if arg in ("-p", "--param"):
            name = next(it).split(":=")[0].split(":")[-1]
            assert name in declared, f"-p {name}: not a parameter of {node_names}"
        elif arg in ("-r", "--remap"):
            assert ":=" in next(it)
        elif arg == "--params-file":
            _check_file(next(it))
        else:
            assert arg == "--ros-args", f"unexpected ROS argument {arg!r}"


def _check_file(name: str) -> None:
    if not (name.startswith("/path/") or SYNOPSIS.search(name) or "/" not in name):
        assert (REPO / name).exists(), f"{name}: no such file in the repository"


def _parser_of(prog: str) -> argparse.ArgumentParser:
    import importlib
    return importlib.import_module(ARGPARSE[prog]).build_parser()


def _subparser(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser | None:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return action.choices.get(name)
    return None


def _check_argparse(prog: str, args: list[str], full: bool) -> None:
    parser = top = _parser_of(prog)
    words = list(args)
    while words and any(isinstance(a, argparse._SubParsersAction) for a in parser._actions):
        choices = words.pop(0).split("|")  # a subcommand (or the alternatives of a synopsis)
        for choice in choices:
            assert _subparser(parser, choice), f"{prog}: no subcommand {choice!r}"
        parser = _subparser(parser, choices[0])
    known = set(parser._option_string_actions)
    for arg in words:
        for option in re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", arg) if arg.startswith(
                ("-", "[")) else ():
            assert option in known, f"{prog} {' '.join(args[:len(args) - len(words)])}: " \
                                    f"no option {option}"
    if full:
        try:
            top.parse_args(args)
        except SystemExit as exc:
            pytest.fail(f"{prog} {' '.join(args)}: argparse exit {exc.code}")


def _help_options(prog: str) -> set[str]:
    out = subprocess.run([sys.executable, "-m", _console_scripts()[prog], "--help"],
                         capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stderr
    return set(re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", out.stdout))


def _check(command: str, written_out: bool = True) -> None:
    words = shlex.split(command)
    prog, args = words[0], words[1:]
    full = written_out and not SYNOPSIS.search(command)
    ros_args = args[args.index("--ros-args"):] if "--ros-args" in args else []
    args = args[:len(args) - len(ros_args)]
    if prog in ARGPARSE:
        _check_argparse(prog, args, full)
        if ros_args:
            _check_ros_args(["detector", "calibrator"] if prog == "sportscal-bringup" else [],
                            ros_args)
    elif prog in HELP_CHECKED:
        options = _help_options(prog)
        for option in re.findall(r"(?<![\w-])(--?[a-z][\w-]*)", " ".join(args)):
            assert option in options, f"{prog}: no option {option}"
    elif prog in NODE_SOURCES:
        assert not args, f"{prog} takes ROS arguments only (after --ros-args): {args}"
        _check_ros_args([prog], ros_args)
    elif prog == "bash":
        _check_file(args[0])
    elif prog == "ros2":
        _check_ros2(args, ros_args)


def _check_ros2(args: list[str], ros_args: list[str]) -> None:
    verb = args[0] if args else ""
    if verb == "run" and len(args) > 1 and args[1] == "sportscal_ros":
        exe = args[2]
        assert exe in _console_scripts(), f"ros2 run: no executable {exe}"
        if exe in NODE_SOURCES:
            _check_ros_args([exe], ros_args)
    elif verb == "launch" and len(args) > 2:
        assert (args[1], args[2]) == ("sportscal_ros", "sportscal.launch.py"), args
        for assignment in args[3:]:
            name, _, value = assignment.partition(":=")
            assert name in _launch_arguments(), f"launch argument {name} not declared"
            if name == "params_file":
                _check_file(value)
    elif verb == "param" and len(args) > 3 and args[1] in ("get", "set", "describe"):
        node = args[2].rsplit("/", 1)[-1]
        if node in NODE_SOURCES:
            assert args[3] in _declared_parameters(node), f"{node} has no parameter {args[3]}"


@pytest.mark.parametrize("where, command, written_out", documented_commands(),
                         ids=[w for w, _, _ in documented_commands()])
def test_documented_command_is_valid(where, command, written_out):
    _check(command, written_out)


def test_commands_were_found():
    """The extraction itself: the known commands of README, msg_docs and config are seen."""
    commands = {c for _, c, _ in documented_commands()}
    for expected in ("bash scripts/main_job.sh", "bash scripts/run_tests.sh",
                     "sportscal-bringup --params-file config/sportscal.yaml -p compressed:=false",
                     "ros2 launch sportscal_ros sportscal.launch.py"):
        assert expected in commands, sorted(commands)
    assert len(commands) >= 30, sorted(commands)


def test_a_wrong_option_is_caught():
    with pytest.raises(AssertionError, match="no option --no-such"):
        _check("sportscal-bag play bags/soccer_synthetic --no-such 1")
    with pytest.raises(BaseException):
        _check("sportscal-bringup --params-file config/sportscal.yaml --compressed maybe")
    with pytest.raises(AssertionError, match="not a parameter"):
        _check("detector --ros-args -p no_such_parameter:=1")
    with pytest.raises(AssertionError, match="not declared"):
        _check("ros2 launch sportscal_ros sportscal.launch.py nope:=1")
