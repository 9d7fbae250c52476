"""Lockstep closed loop over DDS: how fast the graph steps when nobody waits for the wall clock.

Starts ``controller`` (k1 = 4 MN/m, c1 = 0.1 MN s/m, k3 = 1e12 N/m^3, use_sim_time) and
``simulator`` (clock_mode lockstep, 1 kHz plant step, deceleration method from 400 km/h, 3 mm,
end-worn, 2 ms delay / 5 ms lag / 40 kN actuator: config/deceleration-lockstep.yaml) as separate
processes in an isolated DDS domain for --duration seconds of simulated time, and reads the
simulator's report: steps per second, wall time, round trip per step (state published ->
answer received), CPU of both processes. Target (issue 5): >= 2,000 steps/s, i.e. a 60 s run
at 1 kHz in under 30 s. The offline loop (hunting_sim.closed_loop, fused numba kernel) of the
same case is timed too, for scale. Prints and saves bench/results/lockstep.json. Timings only.

    python bench/bench_lockstep.py                 # 60 s of simulated time
    python bench/bench_lockstep.py --duration 10
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np
from bench_realtime import isolated_env, run_pair

RESULTS = Path(__file__).resolve().parent / 'results'


def offline_seconds(duration: float) -> float:
    from hunting_control.control_law import ControlGains
    from hunting_sim.actuator import ActuatorModel
    from hunting_sim.closed_loop import simulate_closed_loop
    from hunting_sim.conicity import Conicity
    from hunting_sim.hv3 import HV3Model
    from hunting_sim.params import load_params
    from hunting_sim.speed_profile import DecelerationProfile

    p = load_params(None)
    g = ControlGains(k1=4.0e6, c1=1.0e5, k3=1.0e12)
    model = HV3Model(p, Conicity.from_stage('end-worn', p), 'active', g)
    x0 = np.zeros(7)
    x0[0] = 3e-3

    def run(fast):
        return simulate_closed_loop(model, DecelerationProfile(400.0, 1.0, 200.0), x0,
                                    duration, gains=g, substeps=4, fast=fast,
                                    actuator=ActuatorModel(0.002, 0.005, 40000.0, 2, 1e-3))

    run(True)  # compile / load caches
    t0 = time.perf_counter()
    run(True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--duration', type=float, default=60.0, help='simulated seconds')
    ap.add_argument('--priority', type=int, default=0, help='SCHED_FIFO priority (0 = off)')
    ap.add_argument('--out', default=str(RESULTS / 'lockstep.json'))
    args = ap.parse_args()
    env = isolated_env()
    load0 = os.getloadavg()
    r = run_pair(env,
                 {'clock_mode': 'lockstep', 'rate_hz': 1000.0, 'profile': 'deceleration',
                  'decel_start_kmh': 400.0, 'decel_rate_kmh_per_s': 1.0,
                  'decel_end_kmh': 200.0, 'initial_y_lead_mm': 3.0,
                  'actuator_delay_s': 0.002, 'actuator_lag_s': 0.005,
                  'actuator_force_max_n': 40000.0, 'duration_s': args.duration,
                  'wait_for_subscribers': 1, 'realtime_priority': args.priority},
                 {'k1': 4.0e6, 'c1': 1.0e5, 'k3': 1.0e12, 'use_sim_time': True,
                  'realtime_priority': args.priority},
                 timeout=args.duration * 10 + 120.0)
    off = offline_seconds(args.duration)
    steps = r['step']
    fig = {
        'benchmark': 'lockstep closed loop, simulator + controller processes over Fast DDS',
        'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                    'platform': platform.platform()},
        'case': 'HV3 end-worn, deceleration 400 km/h at 1 km/h/s, y_lead 3 mm, k1 = 4 MN/m, '
                'c1 = 0.1 MN s/m, k3 = 1e12 N/m^3, tau 2 ms, T_a 5 ms, F_max 40 kN, 1 kHz',
        'scheduling': f'SCHED_FIFO {args.priority}' if args.priority else 'normal',
        'simulated_s': r['sim_time_s'],
        'steps': steps,
        'wall_s': round(r['wall_time_s'], 3),
        'steps_per_s': round(r['loop_rate_hz'], 1),
        'realtime_factor': round(r['sim_time_s'] / r['wall_time_s'], 3),
        'round_trip_ms': {k: round(1e3 * v, 4) for k, v in r['round_trip_s'].items()},
        'step_time_ms': {k: round(1e3 * v, 4) for k, v in r['period_jitter_s'].items()},
        'timeouts': r['guard']['timeouts'],
        'fallback_steps': r['guard']['fallback_steps'],
        'cpu_simulator_share_of_core': round(r['cpu_share'], 3),
        'cpu_controller_share_of_core': round(r['controller_cpu_s'] / r['wall_time_s'], 3),
        'offline_fused_kernel_s': round(off, 4),
        'target_steps_per_s': 2000.0,
        'meets_target': r['loop_rate_hz'] >= 2000.0,
        'load_average_1min_before_after': [round(load0[0], 2), round(os.getloadavg()[0], 2)],
    }
    print(f'lockstep {fig["simulated_s"]:.0f} s at 1 kHz: {steps} steps in {fig["wall_s"]:.2f} s '
          f'= {fig["steps_per_s"]:.0f} steps/s ({fig["realtime_factor"]:.2f} x real time); '
          f'round trip p50/p99 {fig["round_trip_ms"]["p50"]:.3f}/'
          f'{fig["round_trip_ms"]["p99"]:.3f} ms; timeouts {fig["timeouts"]}; CPU sim/ctl '
          f'{fig["cpu_simulator_share_of_core"]:.2f}/{fig["cpu_controller_share_of_core"]:.2f}; '
          f'offline fused kernel {off:.3f} s; load {fig["load_average_1min_before_after"]}')
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(fig, indent=1) + '\n')
    print(f'saved {args.out}')


if __name__ == '__main__':
    main()
