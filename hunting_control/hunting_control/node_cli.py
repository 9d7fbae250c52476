"""The command line of the nodes (``simulator``, ``controller``), checked before rclpy starts.

ROS arguments reach a node after ``--ros-args``; what rclpy does with the rest is to ignore it,
and with a misspelt parameter or node key to ignore that too. So before ``rclpy.init``:

* ``--help`` / ``-h`` print the node's parameters (defaults, units, meaning) and exit 0 without
  starting anything;
* ``-p name:=value`` or ``--params-file`` *before* ``--ros-args`` (where rclpy would drop them)
  are refused with the corrected command line; any other stray argument is refused;
* every ``-p`` name must be a parameter of the node (a near miss is suggested);
* every ``--params-file`` must exist and be YAML of the ROS layout; its node keys must apply to
  this node (``<name>``, ``/<name>``, ``/**``): a file none of whose keys applies is refused, a
  key that matches nothing is warned about (it may be meant for another node); the parameter
  names under the applying keys must be the node's.

Problems are ``NodeCliError`` with one line naming the argument and the rule (exit code USAGE).
"""

from __future__ import annotations

import difflib
import re
from pathlib import Path

import yaml

from .exit_codes import USAGE, epilog

__all__ = ['NodeCliError', 'preflight', 'help_text', 'STANDARD_PARAMETERS']

# parameters every rclpy node has (rclpy declares them)
STANDARD_PARAMETERS = {'use_sim_time': (False, 'use the /clock topic as the node clock')}


class NodeCliError(ValueError):
    """A node's command line breaks a rule (exit code USAGE)."""

    exit_code = USAGE


def help_text(prog: str, summary: str, parameters: dict, examples: list[str]) -> str:
    """The node's --help: summary, usage, every parameter with default and meaning."""
    rows = []
    w = max(len(n) for n in parameters) + 2
    for name, (default, desc) in {**parameters, **STANDARD_PARAMETERS}.items():
        d = repr(default) if isinstance(default, str) else str(default).lower() \
            if isinstance(default, bool) else f'{default:g}' if isinstance(default, float) \
            else str(default)
        rows.append(f'  {name:<{w}} default {d:<12} {desc}')
    ex = '\n'.join(f'  {e}' for e in examples)
    return (f'usage: {prog} [--ros-args [-p NAME:=VALUE ...] [--params-file FILE ...]]\n\n'
            f'{summary}\n\nparameters (ROS parameters: -p NAME:=VALUE after --ros-args, or a '
            f'params file with a "{prog}:" or "/**:" key):\n' + '\n'.join(rows)
            + f'\n\nexamples:\n{ex}\n\n{epilog()}\n')


def _split(argv: list[str]) -> tuple[list[str], list[str]]:
    """(plain arguments, ROS arguments): ROS arguments run from --ros-args to --- or the end."""
    plain, ros = [], []
    inside = False
    for a in argv:
        if a == '--ros-args':
            inside = True
            continue
        if a == '--' and inside:
            inside = False
            continue
        (ros if inside else plain).append(a)
    return plain, ros


def _suggest(name: str, known) -> str:
    near = difflib.get_close_matches(name, list(known), n=1) or \
        [k for k in known if k.lower() == name.lower()]
    return f' (did you mean {near[0]}?)' if near else ''


def _check_file(path: str, node: str, namespace: str, known: dict,
                warnings: list[str]) -> None:
    p = Path(path)
    if not p.is_file():
        raise NodeCliError(f'--params-file {path}: no such file')
    try:
        data = yaml.safe_load(p.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError) as exc:
        raise NodeCliError(f'--params-file {path}: cannot read it ({exc})') from None
    except yaml.YAMLError as exc:
        raise NodeCliError(f'--params-file {path}: not valid YAML '
                           f'({" ".join(str(exc).split())})') from None
    if not isinstance(data, dict) or not data:
        raise NodeCliError(f'--params-file {path}: must map node names to '
                           f'{{ros__parameters: {{...}}}}')
    fqn = (namespace.rstrip('/') + '/' + node) if namespace != '/' else '/' + node
    def applies(key) -> bool:  # rcl's rule: the fully qualified name, '*' and '**' wildcards
        k = str(key) if str(key).startswith('/') else '/' + str(key)
        pattern = re.escape(k).replace(r'/\*\*', '(/[^/]+)*').replace(r'\*', '[^/]+')
        return re.fullmatch(pattern, fqn) is not None
    used = [k for k in data if applies(k)]
    if not used:
        keys = ', '.join(map(str, data))
        raise NodeCliError(f'--params-file {path}: none of its node keys ({keys}) applies to '
                           f'the node {fqn} (use "{node}:" or "/**:")'
                           f'{_suggest(str(next(iter(data))), [node])}')
    for k in data:
        if not applies(k):
            warnings.append(f'--params-file {path}: node key {k!r} does not apply to the {node} '
                            f'node; its parameters are not used here')
    for k in used:
        sec = data[k]
        if not isinstance(sec, dict) or 'ros__parameters' not in sec:
            raise NodeCliError(f'--params-file {path}: {k}: needs a ros__parameters: mapping')
        params = sec['ros__parameters'] or {}
        if not isinstance(params, dict):
            raise NodeCliError(f'--params-file {path}: {k}.ros__parameters: must be a mapping')
        for name in params:
            if name not in known:
                raise NodeCliError(f'--params-file {path}: {name}: not a parameter of the {node} '
                                   f'node{_suggest(str(name), known)}')


def preflight(argv: list[str], node: str, parameters: dict, summary: str,
              examples: list[str]) -> tuple[str | None, list[str]]:
    """Check the node's command line (module docstring). Returns (help text to print and exit
    with 0, or None; warnings to log). Raises NodeCliError."""
    known = {**parameters, **STANDARD_PARAMETERS}
    plain, ros = _split(list(argv[1:]))
    if any(a in ('-h', '--help') for a in plain):
        return help_text(node, summary, parameters, examples), []
    for i, a in enumerate(plain):
        if a in ('-p', '--param', '--params-file'):
            rest = ' '.join(plain[i:])
            raise NodeCliError(f'{a}: a ROS argument goes after --ros-args; rclpy would drop '
                               f'it here: {node} --ros-args {rest}')
        if not a.startswith('__'):  # rclpy's remapping forms (__ns:=, __node:=) are allowed
            raise NodeCliError(f'{a}: unknown argument (see {node} --help)')
    warnings: list[str] = []
    namespace = '/'
    for a in ros:  # a remapped node name or namespace (-r __node:=NAME) changes the keys
        if a.startswith(('__node:=', '__name:=')):
            node = a.split(':=', 1)[1]
        elif a.startswith('__ns:='):
            namespace = a.split(':=', 1)[1] or '/'
    i = 0
    while i < len(ros):
        a = ros[i]
        if a in ('-p', '--param'):
            if i + 1 >= len(ros) or ':=' not in ros[i + 1]:
                raise NodeCliError(f'{a}: expects NAME:=VALUE, got '
                                   f'{ros[i + 1] if i + 1 < len(ros) else "nothing"!r}')
            name = ros[i + 1].split(':=', 1)[0]
            if ':' in name:  # node:name form
                name = name.rsplit(':', 1)[1]
            if name not in known:
                raise NodeCliError(f'-p {ros[i + 1]}: {name} is not a parameter of the {node} '
                                   f'node{_suggest(name, known)} (see {node} --help)')
            i += 2
        elif a == '--params-file':
            if i + 1 >= len(ros):
                raise NodeCliError('--params-file: expects a file')
            _check_file(ros[i + 1], node, namespace, known, warnings)
            i += 2
        else:
            i += 1  # other ROS arguments (-r remaps, --log-level ...) are rclpy's to judge
    return None, warnings


def run_node(argv: list[str], name: str, parameters: dict, summary: str, examples: list[str],
             make_node, run) -> int:
    """The whole life of a node process: ``preflight``, rclpy.init, ``make_node()``,
    ``run(node, executor)`` with an EventsExecutor (an int it returns is the exit code), a
    clean shutdown; one line and the exit code of the table for every way it can end (a
    shutdown by SIGINT/SIGTERM is OK)."""
    import sys

    try:
        text, warnings = preflight(argv, name, parameters, summary, examples)
    except NodeCliError as exc:
        print(f'{name}: {exc}', file=sys.stderr)
        return USAGE
    if text:
        print(text, end='')
        return 0
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from hunting_control.realtime import set_timer_slack
    set_timer_slack()  # before rclpy.init: the DDS threads created from here inherit it
    try:
        rclpy.init(args=argv)
    except Exception as exc:  # noqa: BLE001 - rcl's argument errors: one line, no traceback
        print(f'{name}: invalid ROS arguments: {" ".join(str(exc).split())}', file=sys.stderr)
        return USAGE
    node = None
    rc = 0
    try:
        node = make_node()
        for w in warnings:
            node.get_logger().warning(w)
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
        executor.add_node(node)
        result = run(node, executor)
        if isinstance(result, int) and not isinstance(result, bool):
            rc = result  # the node's own verdict (the simulator: a diverged run, 3 or 4)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:  # noqa: BLE001 - one line, no traceback
        if rclpy.ok():  # a real error (an invalid parameter, a parameter of the wrong type)
            print(f'{name}: invalid parameter: {" ".join(str(exc).split())}', file=sys.stderr)
            rc = USAGE
        # else: SIGINT/SIGTERM shut the context down while rcl was being called: a clean stop
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc
