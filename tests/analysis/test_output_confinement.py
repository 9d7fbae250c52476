"""Nothing is written outside the output directory given (issue 11, fault 6): property tests
over the commands that write a directory of results from a recording, `hunting bag analyse
BAG --out DIR` and `hunting bag compare A B --out DIR`, run in-process as a user runs them,
from a sandbox that is both the working directory and HOME. Hypothesis draws the directory
(relative, nested, with '.' and '..' segments that stay in the sandbox, absolute, odd
characters, an existing file in the way) and the threshold (valid, negative, NaN, huge).

Property: every file created or changed anywhere in the sandbox lies inside the resolved
output directory; a refused input (exit 2) writes nothing at all; the recordings are never
touched. (Caches of the installation - numba's, matplotlib's font cache - are outside the
sandbox and are not outputs.)"""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from synthetic import Record, write_bag

from hunting_analysis import cli
from hunting_control.exit_codes import OK, USAGE

SEGMENT = st.text(alphabet='abcXYZ019 _-.é', min_size=1, max_size=8).filter(
    lambda s: s not in ('.', '..') and not s.startswith('-'))


@st.composite
def out_dirs(draw):
    """(argument as typed, kind): a path that stays inside the sandbox."""
    segs = draw(st.lists(SEGMENT, min_size=1, max_size=3))
    # '.' and '..' that never climb above the sandbox: '..' only after a real segment
    parts = []
    for s in segs:
        parts.append(s)
        extra = draw(st.sampled_from(['', '.', '..']))
        if extra == '..':
            parts += ['..', s]
        elif extra == '.':
            parts.append('.')
    kind = draw(st.sampled_from(['relative', 'absolute', 'file-in-the-way']))
    return os.path.join(*parts), kind


THRESHOLDS = st.one_of(
    st.floats(min_value=0.05, max_value=10.0),                # valid
    st.sampled_from([-1.0, 0.0, math.nan, math.inf, 1e6]),    # refused
)


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(root)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in root.rglob('*') if p.is_file()}


@pytest.fixture(scope='module')
def recordings(tmp_path_factory):
    d = tmp_path_factory.mktemp('bags')
    a = write_bag(d / 'a', Record.deceleration(T=12.0, t_decay=6.0))
    b = write_bag(d / 'b', Record.deceleration(T=12.0, t_decay=8.0, f=6.5))
    return a, b


@pytest.fixture(scope='module')
def caches(tmp_path_factory):
    return tmp_path_factory.mktemp('caches')


def _run(capsys, args) -> tuple[int, str]:
    try:
        rc = cli.main(args)
    except SystemExit as exc:  # argparse
        rc = exc.code
    out, err = capsys.readouterr()
    assert 'Traceback' not in out + err
    return rc, err


@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(out=out_dirs(), threshold=THRESHOLDS, command=st.sampled_from(['analyse', 'compare']))
def test_outputs_stay_inside_the_directory_given(capsys, tmp_path_factory, monkeypatch,
                                                 recordings, caches, out, threshold, command):
    sandbox = tmp_path_factory.mktemp('sandbox')
    monkeypatch.chdir(sandbox)
    monkeypatch.setenv('HOME', str(sandbox))
    monkeypatch.setenv('MPLCONFIGDIR', str(caches))  # matplotlib's font cache: not an output
    rel, kind = out
    target = (sandbox / rel) if kind == 'absolute' else Path(rel)
    if kind == 'file-in-the-way':
        first = sandbox / Path(rel).parts[0]
        first.write_text('not a directory\n')
    bags = [str(recordings[0])] + ([str(recordings[1])] if command == 'compare' else [])
    bags_before = {b: _snapshot(Path(b)) for b in bags}
    before = _snapshot(sandbox)
    rc, err = _run(capsys, ['bag', command, *bags, '--out', str(target),
                            '--threshold', repr(threshold)])
    after = _snapshot(sandbox)
    changed = {p for p in after if before.get(p) != after[p]}
    valid_threshold = math.isfinite(threshold) and 0 < threshold <= 10
    blocked = kind == 'file-in-the-way'
    if not valid_threshold or blocked:  # refused, naming one of the inputs at fault
        assert rc == USAGE, f'exit {rc}: {err}'
        assert (not valid_threshold and '--threshold' in err) or (blocked and '--out' in err)
    if rc == OK:
        assert changed, 'a successful run wrote nothing'
        root = (sandbox / target).resolve()
        for p in changed:
            assert (sandbox / p).resolve().is_relative_to(root), \
                f'{p} written outside --out {target}'
    else:
        assert not changed, f'a refused run (exit {rc}) wrote {sorted(changed)}'
    for b in bags:
        assert _snapshot(Path(b)) == bags_before[b], f'the recording {b} was changed'
