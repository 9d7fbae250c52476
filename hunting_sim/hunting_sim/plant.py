"""The stepping plant: HV3 model + actuator + speed profile, one fixed step at a time.

This is the object the simulator node wraps. One step k covers [t_k, t_k + dt_step) with
t_k = k * dt_step (computed, not accumulated, so that every consumer gets bit-identical times):

    m = plant.measure()            # state and outputs at t_k (command in effect at t_k)
    plant.apply_command(F, t_k)    # hand a command to the actuator (delay FIFO)
    plant.advance()                # RK4 sub-steps over the step, command held (ZOH)

The actuator force in the equations is the delayed, saturated command (``ActuatorModel``);
with T_a > 0 the lag state F_a is the 8th state and is integrated with the vehicle. The model's
own control gains are not used here: the controller is outside the plant (closed_loop.py or the
controller node). The passive bogie has no actuator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .actuator import ActuatorModel
from .hv3 import N_OUT, OUTPUT_NAMES, HV3Model, hv3_outputs
from .integrators import rk4_advance

__all__ = ['Plant', 'Measurement']

_IDX = {k: i for i, k in enumerate(OUTPUT_NAMES)}


@dataclass(frozen=True)
class Measurement:
    """What the plant publishes at t_k (SI). psi is the frame yaw relative to the carbody (= psi
    in HV3); stroke = b_d psi; accelerations are raw (not band-limited); actuator_force is the
    force acting on the frame (F_a, left of the pair)."""

    t: float
    k: int
    speed: float
    psi: float
    psi_rate: float
    stroke: float
    stroke_rate: float
    frame_acc_centre: float
    frame_acc_sensor: float
    carbody_acc: float
    y_lead: float
    y_trail: float
    actuator_force: float


class Plant:
    """Fixed-step HV3 plant (see module docstring).

    Parameters: model (HV3Model; its gains are ignored), profile (SpeedProfile), x0 (7 states, or
    8 with the lag state; a 7-state x0 gets F_a = 0 appended when the actuator has a lag),
    dt_step [s], substeps (RK4 sub-steps per step), actuator (ActuatorModel; None on the active
    bogie means the ideal actuator: no delay, no lag, no saturation).
    """

    def __init__(self, model: HV3Model, profile, x0, dt_step: float = 1e-3, substeps: int = 4,
                 actuator: ActuatorModel | None = None):
        if not (dt_step > 0.0) or not np.isfinite(dt_step):
            raise ValueError(f'dt_step: must be finite and > 0, got {dt_step!r}')
        if int(substeps) < 1:
            raise ValueError(f'substeps: must be >= 1, got {substeps!r}')
        self.active = model.bogie == 'active'
        if not self.active and actuator is not None:
            raise ValueError('the passive bogie has no actuator: pass actuator=None')
        if self.active and actuator is None:
            actuator = ActuatorModel(dt_hint=dt_step)
        self.actuator = actuator
        lag = actuator.T_a if self.active else 0.0
        # the plant's own model: same physics, external command, the actuator's lag
        base = HV3Model(model.params, model.conicity, model.bogie, None, lag)
        self.model = base
        self.p, self.bx, self.bc = base.kernel_args(external=True)
        x0 = np.asarray(x0, dtype=np.float64).reshape(-1)
        if x0.size == 7 and base.n_states == 8:
            x0 = np.append(x0, 0.0)
        if x0.size != base.n_states:
            raise ValueError(f'x0: expected {base.n_states} states, got {x0.size}')
        self.profile = profile
        tk, vk = profile.knots()
        self.tk = np.ascontiguousarray(tk, dtype=np.float64)
        self.vk = np.ascontiguousarray(vk, dtype=np.float64)
        self.dt_step = float(dt_step)
        self.substeps = int(substeps)
        self.x = x0.copy()
        self.k = 0
        self.t = 0.0
        n = base.n_states
        self._w = [np.empty(n) for _ in range(5)]
        self._out = np.empty(N_OUT)
        self.last_input = 0.0

    @property
    def n_states(self) -> int:
        return self.model.n_states

    def speed(self, t: float | None = None) -> float:
        return float(np.interp(self.t if t is None else t, self.tk, self.vk))

    def current_input(self) -> float:
        """The actuator input F_a* in effect now (delayed, saturated command; 0 if passive)."""
        return self.actuator.effective_force(self.t) if self.active else 0.0

    def measure(self) -> Measurement:
        u = self.current_input()
        V = self.speed()
        o = self._out
        hv3_outputs(self.x, V, self.p, self.bx, self.bc, u, o)
        return Measurement(
            t=self.t, k=self.k, speed=V, psi=o[_IDX['psi']], psi_rate=o[_IDX['psi_rate']],
            stroke=o[_IDX['stroke']], stroke_rate=o[_IDX['stroke_rate']],
            frame_acc_centre=o[_IDX['frame_acc_centre']],
            frame_acc_sensor=o[_IDX['frame_acc_sensor']], carbody_acc=o[_IDX['carbody_acc']],
            y_lead=o[_IDX['y_lead']], y_trail=o[_IDX['y_trail']],
            actuator_force=o[_IDX['control_force']])

    def apply_command(self, forces, t_cmd: float | None = None) -> None:
        """Hand a command [N] (issued at t_cmd, default now) to the actuator model."""
        if not self.active:
            raise ValueError('the passive bogie has no actuator')
        self.actuator.submit(forces, self.t if t_cmd is None else t_cmd)

    def advance(self) -> None:
        """Integrate one step dt_step (RK4 sub-steps, command held over the step)."""
        u = self.current_input()
        self.last_input = u
        w = self._w
        rk4_advance(self.x, self.t, self.dt_step, self.substeps, self.p, self.bx, self.bc, u,
                    self.tk, self.vk, w[0], w[1], w[2], w[3], w[4])
        self.k += 1
        self.t = self.k * self.dt_step
