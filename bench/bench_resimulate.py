#!/usr/bin/env python3
"""Resimulation benchmark: ``hunting bag resimulate`` (hunting_analysis.resimulate), the
simulator's stepping loop with the controller in-process, as steps per second and a multiple of
real time, HV3 and the full vehicle, beside the fused offline kernel of the same run.

The recordings are synthetic real MCAP (tests/analysis/synthetic.py) holding the simulator's and
the controller's parameter snapshots of a 64 s deceleration (400 -> 240 km/h at 2.5 km/h/s,
1 kHz, end-worn, k1 2e6 N/m, c1 1e5 N s/m, k3 1e12 N/m^3): the states are not the model's
motion, so the reproduction gate fails by design; only the timing is used. Prints and writes
bench/results/resimulate.json. Timings only, no assertions.

    python bench/bench_resimulate.py [--seconds 64]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

TOP = Path(__file__).resolve().parents[1]
RESULTS = TOP / 'bench' / 'results'
sys.path.insert(0, str(TOP / 'tests' / 'analysis'))

GAINS = {'k1': 2e6, 'c1': 1e5, 'k2': 0.0, 'k3': 1e12, 'c3': 0.0, 'mode': 'active'}


def _bag(path: Path, model: str, seconds: float) -> Path:
    from synthetic import Record, snapshot, typestore, write_bag

    rec = Record.deceleration(T=seconds + 0.0011, t_decay=seconds / 2,
                              n_bogies=2 if model == 'full' else 1)
    ts = typestore()
    sim = {'model': model, 'wear': 'end-worn', 'bogie': 'active', 'clock_mode': 'lockstep',
           'rate_hz': 1000.0, 'substeps': 4, 'profile': 'deceleration',
           'decel_start_kmh': 400.0, 'decel_rate_kmh_per_s': 2.5, 'decel_end_kmh': 240.0,
           'duration_s': seconds, 'initial_y_lead_mm': 3.0}
    snaps = [('/simulator/parameters', snapshot(ts, '/simulator', sim)),
             ('/controller/parameters', snapshot(ts, '/controller', GAINS))]
    return write_bag(path, rec, snapshots=snaps)


def _offline(model: str, seconds: float) -> float:
    from hunting_control.control_law import ControlGains
    from hunting_sim.closed_loop import simulate_closed_loop
    from hunting_sim.speed_profile import DecelerationProfile
    from hunting_sim.vehicles import build_vehicle

    g = ControlGains(k1=2e6, c1=1e5, k3=1e12)
    m = build_vehicle(model, None, wear='end-worn', bogie='active', gains=g)
    x0 = m.initial_state(3e-3)

    def run():
        simulate_closed_loop(m, DecelerationProfile(400.0, 2.5, 240.0), x0, seconds, gains=g)

    run()
    t0 = time.perf_counter()
    run()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--seconds', type=float, default=64.0, help='simulated seconds')
    ap.add_argument('--out', default=str(RESULTS / 'resimulate.json'))
    args = ap.parse_args()
    from hunting_analysis.resimulate import resimulate

    load0 = os.getloadavg()
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        for model in ('hv3', 'full'):
            bag = _bag(Path(tmp) / model, model, args.seconds)
            resimulate(bag)  # numba caches loaded, imports done
            t0 = time.perf_counter()
            r = resimulate(bag)
            total = time.perf_counter() - t0
            off = _offline(model, args.seconds)
            runs[model] = {'steps': r.n_resimulated - 1, 'loop_s': round(r.wall_s, 3),
                           'steps_per_s': round(r.steps_per_s, 1),
                           'realtime_factor': round(args.seconds / r.wall_s, 2),
                           'total_with_bag_s': round(total, 3),
                           'offline_fused_kernel_s': round(off, 4),
                           'loop_over_fused': round(r.wall_s / off, 1)}
            print(f'{model}: {r.n_resimulated - 1} steps in {r.wall_s:.2f} s = '
                  f'{r.steps_per_s:,.0f} steps/s ({args.seconds / r.wall_s:.1f} x real time; '
                  f'{total:.2f} s with the bag), fused offline kernel {off:.3f} s')
    fig = {'benchmark': 'hunting bag resimulate: the stepping loop with the controller in-process',
           'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                       'platform': platform.platform()},
           'case': f'deceleration 400 -> 240 km/h at 2.5 km/h/s, {args.seconds:g} s at 1 kHz, '
                   'end-worn, k1 2e6, c1 1e5, k3 1e12',
           'runs': runs, 'target_realtime_factor': 5.0,
           'meets_target': all(v['realtime_factor'] >= 5.0 for v in runs.values()),
           'load_average_1min_before_after': [round(load0[0], 2), round(os.getloadavg()[0], 2)]}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(fig, indent=1) + '\n')
    print(f'saved {args.out}')


if __name__ == '__main__':
    main()
