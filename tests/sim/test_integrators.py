"""Fixed-step RK4 (real-time path) against adaptive scipy integration on a hunting transient."""

import time

import numpy as np

from hunting_control.control_law import ControlGains
from hunting_sim.closed_loop import simulate_adaptive, simulate_closed_loop
from hunting_sim.conicity import Conicity
from hunting_sim.hv3 import HV3Model
from hunting_sim.integrators import integrate_fixed
from hunting_sim.params import load_params
from hunting_sim.speed_profile import ConstantSpeed, RampSpeed

P = load_params()
END = Conicity.from_stage('end-worn', P)


def test_fixed_step_vs_adaptive_10s_hunting_transient():
    """End-worn passive bogie at 350 km/h (above V_H ~ 318 km/h), y = 3 mm: the motion grows
    into the limit cycle (~6.7 mm, 8.2 Hz) within the 10 s. Bound asserted: |y_RK4 - y_ref| <
    1e-6 m and every state error < 1e-4 of that state's range over the run (RK4, dt = 1 ms,
    4 sub-steps, against DOP853 at rtol 1e-10)."""
    m = HV3Model(P, END)
    prof = ConstantSpeed(350.0)
    x0 = np.zeros(7)
    x0[0] = 3e-3
    t0 = time.perf_counter()
    fx = simulate_closed_loop(m, prof, x0, 10.0, controller_rate=1000.0, substeps=4,
                              record_every=10)
    t1 = time.perf_counter()
    ad = simulate_adaptive(m, prof, x0, 10.0, t_eval=fx.t, rtol=1e-10, atol=1e-13)
    t2 = time.perf_counter()
    err = np.max(np.abs(fx.x - ad.x), axis=1)
    rng = np.max(fx.x, axis=1) - np.min(fx.x, axis=1)
    print(f'\nfixed {t1 - t0:.3f} s, adaptive {t2 - t1:.3f} s ({ad.meta["nfev"]} rhs calls)')
    for name, e, r in zip(fx.state_names, err, rng, strict=True):
        print(f'  {name:7s} max error {e:.3e}  range {r:.3e}  relative {e / r:.2e}')
    assert np.max(np.abs(fx.x[0])) > 5e-3  # it did hunt
    assert err[0] < 1e-6
    assert np.all(err / rng < 1e-4)


def test_discrete_controller_converges_to_continuous_law():
    """The continuous law evaluated inside RK4 (integrate_fixed) vs the discrete controller with
    ZOH (an effective half-period delay): the difference is real, O(1/controller_rate), and
    shrinks ~4x from 1 kHz to 4 kHz (same RK4 sub-step 0.25 ms in all runs)."""
    g = ControlGains(k1=4e6, c1=1e5)
    m = HV3Model(P, END, 'active', g)
    prof = RampSpeed(300.0, 250.0, 3.0)
    x0 = np.zeros(7)
    x0[0] = 3e-3
    t, X = integrate_fixed(m, prof, x0, 3.0, dt=1e-3, substeps=4)
    rel = []
    for rate, sub in ((1000.0, 4), (4000.0, 1)):
        cl = simulate_closed_loop(m, prof, x0, 3.0, controller_rate=rate, substeps=sub)
        dec = int(rate / 1000.0)
        rel.append(np.max(np.abs(X[0] - cl.x[0, ::dec])) / np.max(np.abs(X[0])))
    print(f'\ncontinuous law vs ZOH controller at 1 kHz / 4 kHz: relative difference in y '
          f'{rel[0]:.2e} / {rel[1]:.2e} (ratio {rel[0] / rel[1]:.2f})')
    assert 3.0 < rel[0] / rel[1] < 5.0
