"""The real-time loop under CPU load, and a soak (issue 11): timings only, never assertions.

Load table: for each scheduling series (normal; SCHED_FIFO through ``realtime_priority`` on both
nodes, when this process may set it) and each number of CPU hogs (busy-loop processes, default
0, 1, 2, 3: more than the two cores of the development machine), a real-time run of
``--duration`` s at 1 kHz (controller k1 = 2 MN/m, c1 = 50 kN s/m; simulator end-worn, 350 km/h)
beside the hogs. Figures from the simulator's end-of-run report: on-time share, fallback share
(steps in fallback / steps), fallback episodes, longest fallback, recovery time after valid
commands returned, round trip p50/p99, machine load average before and after.

    python bench/bench_load.py                      # 0-3 hogs, normal and SCHED_FIFO 80, 20 s
    python bench/bench_load.py --hogs 0,3 --priorities 0 --duration 10

Soak (``--soak MINUTES``, not run in CI; 30 minutes for the issue's figure): one real-time run
at 1 kHz with the project's recorder, sampling every minute the RSS of each process and the
simulator's /diagnostics window (on-time share, loop rate) from its log's progress lines; RSS at
start and end. ``--soak 30`` takes 30 minutes.

The JSON (bench/results/load.json, soak.json) records the machine's load average and a note
saying whether other work shared the machine: pass ``--note``.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_realtime import RESULTS, command, isolated_env, run_pair  # noqa: E402


def _hog() -> None:  # a busy loop, until terminated
    signal.signal(signal.SIGTERM, lambda *_: os._exit(0))
    x = 0
    while True:
        x += 1


def start_hogs(n: int) -> list[mp.Process]:
    hogs = [mp.Process(target=_hog, daemon=True) for _ in range(n)]
    for h in hogs:
        h.start()
    return hogs


def stop_hogs(hogs: list[mp.Process]) -> None:
    for h in hogs:
        h.terminate()
    for h in hogs:
        h.join(timeout=5)


def fifo_permitted() -> str:
    """'' when SCHED_FIFO can be set here (checked in a child), else why not."""
    r = subprocess.run([sys.executable, '-c', 'import os; os.sched_setscheduler(0, '
                        'os.SCHED_FIFO, os.sched_param(1))'], capture_output=True, text=True)
    return '' if r.returncode == 0 else (r.stderr.strip().splitlines() or ['refused'])[-1]


def load_figures(r: dict) -> dict:
    g = r['guard']
    ep = r.get('fallback_episodes', {})
    steps = max(1, r['step'])
    return {
        'on_time_share': r['on_time_share'],
        'fallback_share': g['fallback_steps'] / steps,
        'fallback_episodes': ep.get('episodes'),
        'fallback_longest_s': ep.get('longest_s'),
        'recovery_last_s': ep.get('last_recovery_s'),
        'recovery_max_s': ep.get('max_recovery_s'),
        'round_trip_ms': {k: round(1e3 * v, 3) if v is not None else None
                          for k, v in r['round_trip_s'].items()},
        'commands_rejected_stale': g['rejected']['stale'],
        'max_applied_command_age_ms': round(1e3 * r.get('max_applied_command_age_s', 0.0), 3),
        'cpu_simulator_share_of_core': round(r['cpu_share'], 3),
        'cpu_controller_share_of_core': round(r['controller_cpu_s'] / r['wall_time_s'], 3),
    }


def run_load(args) -> dict:
    env = isolated_env()
    prios = [int(p) for p in args.priorities.split(',')]
    why = fifo_permitted()
    out = {'kind': 'load', 'host': platform.node(), 'cpus': os.cpu_count(),
           'duration_s': args.duration, 'rate_hz': 1000.0, 'note': args.note,
           'sched_fifo_permitted': not why, 'sched_fifo_refused_because': why, 'series': []}
    for prio in prios:
        if prio and why:
            print(f'SCHED_FIFO refused here ({why}): series {prio} skipped')
            continue
        for n in [int(h) for h in args.hogs.split(',')]:
            hogs = start_hogs(n)
            time.sleep(0.5)
            load0 = os.getloadavg()
            try:
                r = run_pair(env, dict(clock_mode='realtime', rate_hz=1000.0, speed_kmh=350.0,
                                       duration_s=args.duration, wait_for_subscribers=1,
                                       realtime_priority=prio),
                             dict(k1=2.0e6, c1=5.0e4, realtime_priority=prio),
                             timeout=args.duration + 120.0)
            finally:
                stop_hogs(hogs)
            row = {'hogs': n, 'realtime_priority': prio, 'load_before': load0,
                   'load_after': os.getloadavg(), **load_figures(r)}
            out['series'].append(row)
            print(f"prio {prio:2d} hogs {n}: on time {100 * row['on_time_share']:.2f} %, "
                  f"fallback {100 * row['fallback_share']:.2f} % "
                  f"({row['fallback_episodes']} episodes, longest "
                  f"{row['fallback_longest_s']:.3f} s), round trip p50/p99 "
                  f"{row['round_trip_ms']['p50']}/{row['round_trip_ms']['p99']} ms", flush=True)
    return out


def _progress(log: Path) -> list[dict]:
    """The simulator's progress lines (every 10 s): wall stamp, the loop rate of the last
    10 s and the last diagnostics window's on-time share (a 1 s window every 10 s: six samples
    a minute)."""
    rows = []
    for x in log.read_text().splitlines():
        if ']: step ' in x and 'on time (last window)' in x:
            stamp = float(x.split('] [', 1)[1].split(']', 1)[0])
            share = float(x.rsplit('on time (last window) ', 1)[1].split(' %')[0]) / 100
            rate = float(x.rsplit(' steps/s', 1)[0].rsplit(', ', 1)[1])
            rows.append({'stamp': stamp, 'steps_per_s': rate, 'on_time_share_window': share})
    if rows:
        t0 = rows[0]['stamp']
        for r in rows:
            r['minute'] = int((r['stamp'] - t0) // 60)
    return rows


def per_minute(rows: list[dict]) -> list[dict]:
    """Mean on-time share and loop rate per minute of the progress samples."""
    out = {}
    for r in rows:
        out.setdefault(r['minute'], []).append(r)
    return [{'minute': m, 'on_time_share': round(sum(r['on_time_share_window'] for r in v)
                                                 / len(v), 4),
             'steps_per_s': round(sum(r['steps_per_s'] for r in v) / len(v), 1)}
            for m, v in sorted(out.items())]


def run_soak(args) -> dict:
    env = isolated_env()
    minutes = float(args.soak)
    tmp = Path(tempfile.mkdtemp(prefix='hunting-soak-'))
    report = tmp / 'report.json'
    logs = {k: open(tmp / f'{k}.log', 'w') for k in ('controller', 'simulator', 'recorder')}  # noqa: SIM115
    rec_exe = [sys.executable, '-m', 'hunting_analysis.recorder_node']
    procs = {
        'recorder': subprocess.Popen(rec_exe + ['-o', str(tmp / 'bag')], env=env,
                                     stdout=logs['recorder'], stderr=subprocess.STDOUT),
        'controller': subprocess.Popen(command('controller', k1=2.0e6, c1=5.0e4,
                                               realtime_priority=args.soak_priority),
                                       env=env, stdout=logs['controller'],
                                       stderr=subprocess.STDOUT),
    }
    procs['simulator'] = subprocess.Popen(
        command('simulator', clock_mode='realtime', duration_s=60.0 * minutes,
                wait_for_subscribers=2, report_file=str(report), diagnostics_rate_hz=1.0,
                realtime_priority=args.soak_priority),
        env=env, stdout=logs['simulator'], stderr=subprocess.STDOUT)
    ps = {k: psutil.Process(p.pid) for k, p in procs.items()}
    samples = []
    # the start figure once the loop runs (imports, numba kernels and DDS set up)
    t_wait = time.monotonic() + 120.0
    while time.monotonic() < t_wait and procs['simulator'].poll() is None and \
            'simulator ready' not in (tmp / 'simulator.log').read_text():
        time.sleep(0.5)
    time.sleep(2.0)
    t0 = time.monotonic()
    try:
        while procs['simulator'].poll() is None:
            # CPU seconds of each process and the VM's steal time (the host's other tenants),
            # so that a loop that degrades over the run can be told from a machine that does
            samples.append({'t_s': round(time.monotonic() - t0, 1),
                            'rss_mb': {k: round(p.memory_info().rss / 2**20, 1)
                                       for k, p in ps.items() if p.is_running()},
                            'cpu_s': {k: round(sum(p.cpu_times()[:2]), 2)
                                      for k, p in ps.items() if p.is_running()},
                            'steal_s': round(getattr(psutil.cpu_times(), 'steal', 0.0), 2),
                            'load': os.getloadavg()})
            time.sleep(min(60.0, 6.0 * minutes))
    finally:
        for k in ('simulator', 'controller', 'recorder'):
            p = procs[k]
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
                try:
                    p.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    p.kill()
        for fh in logs.values():
            fh.close()
    r = json.loads(report.read_text()) if report.exists() else {}
    return {'kind': 'soak', 'minutes': minutes, 'note': args.note, 'dir': str(tmp),
            'rss_start_mb': samples[0]['rss_mb'] if samples else None,
            'rss_end_mb': samples[-1]['rss_mb'] if samples else None,
            'samples': samples, 'progress': _progress(tmp / 'simulator.log'),
            'per_minute': per_minute(_progress(tmp / 'simulator.log')),
            'on_time_share': r.get('on_time_share'), 'loop_rate_hz': r.get('loop_rate_hz'),
            'fallback_episodes': r.get('fallback_episodes', {}).get('episodes')}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--duration', type=float, default=20.0, help='each run [s]')
    ap.add_argument('--hogs', default='0,1,2,3', help='numbers of CPU hogs')
    ap.add_argument('--priorities', default='0,80',
                    help='realtime_priority series (0 = normal scheduling)')
    ap.add_argument('--soak', type=float, default=None, metavar='MINUTES',
                    help='run the soak instead (30 for the issue figure)')
    ap.add_argument('--soak-priority', type=int, default=0)
    ap.add_argument('--note', default='', help='what else ran on the machine')
    ap.add_argument('--out', default=None)
    args = ap.parse_args()
    res = run_soak(args) if args.soak else run_load(args)
    out = Path(args.out) if args.out else RESULTS / ('soak.json' if args.soak else 'load.json')
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1) + '\n')
    print(f'saved {out}')


if __name__ == '__main__':
    main()
