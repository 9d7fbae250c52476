#!/usr/bin/env python3
"""Benchmark of `hunting sweep` with ``compute: [deceleration]`` (docs/sweeps.md): the cost of
one deceleration point (a closed-loop run of the paper's method) on HV3 and the full vehicle,
on a LocalCluster of 1 and of 2 worker processes, and the wall time of the paper's full-vehicle
map (docs/examples/sweep-full-deceleration.yaml, 16 points).

Target: the 16-point full-vehicle map in under 60 s wall on two cores (a design map by the
paper's own method in about a minute). Timings only, no assertions; the machine's load is
recorded (os.getloadavg): on a shared machine the rates are pessimistic.

    source env.sh && python bench/bench_sweep_deceleration.py [--out FILE]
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

from hunting_analysis.sweep import run_sweep
from hunting_analysis.sweep_spec import load_spec, parse_spec

TOP = Path(__file__).resolve().parents[1]
MAP = TOP / 'docs' / 'examples' / 'sweep-full-deceleration.yaml'
TARGET_MAP_S = 60.0


def grid(model: str) -> dict:
    """4 points (k1 x c1) whose runs end below the critical speed."""
    dec = ({'start_kmh': 300.0, 'rate_kmh_per_s': 2.5, 'end_kmh': 100.0} if model == 'hv3'
           else {'start_kmh': 400.0, 'rate_kmh_per_s': 2.5, 'end_kmh': 240.0})
    return {'model': model, 'compute': ['deceleration'], 'bogie': 'active',
            'fixed': {'k3': 1.0e12} if model == 'full' else {},
            'axes': {'k1': [1.0e6, 2.0e6], 'c1': [5.0e4, 1.0e5]}, 'deceleration': dec}


def timed(spec, workers: int, tmp: str) -> dict:
    out = tempfile.mkdtemp(dir=tmp)
    t0 = time.perf_counter()
    s = run_sweep(spec, out, workers=workers, progress=False, chunk=1)
    wall = time.perf_counter() - t0
    run_s = (spec.deceleration['start_kmh'] - spec.deceleration['end_kmh']) \
        / spec.deceleration['rate_kmh_per_s']
    return {'points': s['computed'], 'failed': s['failed_points'], 'wall_s': wall,
            'warm_up_s': s['warm_up_s'], 'compute_s': s['compute_s'],
            'points_per_s': s['computed'] / s['compute_s'],
            'simulated_s_per_point': run_s,
            'real_time_multiple_per_worker': run_s * s['computed'] / s['compute_s'] / workers}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', default=str(TOP / 'bench' / 'results' / 'sweep_deceleration.json'),
                    help='the JSON file (default: bench/results/sweep_deceleration.json)')
    args = ap.parse_args()
    res = {'machine': platform.platform(), 'cpus': os.cpu_count(),
           'python': sys.version.split()[0], 'load_before': os.getloadavg(),
           'target_full_map_s': TARGET_MAP_S}
    with tempfile.TemporaryDirectory() as tmp:
        for model in ('hv3', 'full'):
            spec = parse_spec(grid(model))
            for w in (1, 2):
                r = timed(spec, w, tmp)
                res[f'{model}_{w}_workers'] = r
                print(f'{model}, {w} worker(s): {r["points"]} points, '
                      f'{r["points_per_s"]:.2f} points/s ({r["simulated_s_per_point"]:.0f} s '
                      f'of run a point: {r["real_time_multiple_per_worker"]:.0f}x real time a '
                      f'worker), wall {r["wall_s"]:.1f} s')
        r = timed(load_spec(str(MAP)), 2, tmp)
        r['target_met'] = r['wall_s'] < TARGET_MAP_S
        res['full_map_16_points_2_workers'] = r
        print(f'full-vehicle map (16 points, 2 workers): wall {r["wall_s"]:.1f} s (target '
              f'{TARGET_MAP_S:g} s: {"met" if r["target_met"] else "missed"})')
    res['load_after'] = os.getloadavg()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(res, indent=1, default=float))
    print(f'wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
