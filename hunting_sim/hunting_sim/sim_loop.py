"""The simulator's stepping loop, ROS-free: lockstep and real-time cycles, fail-safe selection,
loop statistics, diagnostics content and the end-of-run report (docs/graph.md).

Per step k (t_k = k / rate_hz):

1. ``transport.publish(k)`` sends the prepared state of step k (and /clock in lockstep);
2. commands arrive through ``on_command`` (called by the transport's subscription callback):
   every one goes through ``CommandGuard`` (validity, staleness); lockstep waits (bounded by
   ``lockstep_timeout_s``) for the answer with ``seq == k``; real time waits for it only until
   the cycle's command budget runs out and otherwise keeps the newest valid command (ZOH);
3. the command goes to the plant's actuator model (delay, lag, saturation) or, in fallback, the
   passive damper force of the fail-safe;
4. the plant advances one step; ``transport.prepare(measurement, fallback)`` builds the next
   message.

The real-time loop paces itself on absolute ``perf_counter`` deadlines (sleep in the transport
until ``IDLE_WAKE_MARGIN_S`` before a deadline or ``ANSWER_WAKE_MARGIN_S`` before the end of
the command budget, then poll it); it
never relies on an executor timer. The transport is anything with
``prepare(measurement, fallback)``, ``publish(k)``, ``spin(timeout)``, ``ok()``,
``log(level, text)`` and ``diagnostics()``: the ROS node (simulator_node.py), or any other
carrier of the same protocol.
"""

from __future__ import annotations

import copy
import gc
import json
import math
import time

import numpy as np

from .command_guard import CommandGuard, passive_damper_force
from .command_sources import CommandSources
from .divergence import DivergenceMonitor
from .fallback_episodes import FallbackEpisodes
from .loop_stats import LoopStats
from .plant import Measurement, Plant
from .sim_config import SimConfig, build_setup

__all__ = ['SimulationLoop', 'LOST_PROBE_S', 'PROGRESS_PERIOD_S', 'IDLE_WAKE_MARGIN_S',
           'ANSWER_WAKE_MARGIN_S',
           'report_json']

# After a lockstep timeout the simulator stops waiting the full timeout on every step: it waits
# this long (or the timeout, if shorter) until the controller answers again.
LOST_PROBE_S = 0.002
# A progress line on the log this often (wall clock), so a long run is visibly alive.
PROGRESS_PERIOD_S = 10.0
# A sleeping wait (the transport's spin(timeout)) ends 30-90 us after its timeout typically and
# 150 us or more in 1 of 1000 on this class of machine, and much later when a VM's host has
# descheduled the idle vCPU (docs/reliability.md, 'The idle 1 kHz loop'): the real-time loop
# sleeps until IDLE_WAKE_MARGIN_S before a deadline and polls the rest (the vCPU stays awake);
# it waits for the answer the same way, polling only the last ANSWER_WAKE_MARGIN_S of the
# budget (polling longer takes the core from the threads that deliver the answer).
IDLE_WAKE_MARGIN_S = 5e-4
ANSWER_WAKE_MARGIN_S = 2e-4
RING = 8192  # publish times kept per seq (round trips and real-time staleness)


class SimulationLoop:
    """One simulator run over a transport (see the module docstring)."""

    def __init__(self, cfg: SimConfig, transport):
        self.cfg = cfg
        self.transport = transport
        self.setup = s = build_setup(cfg)
        self.dt = s.dt
        self.realtime = cfg.clock_mode == 'realtime'
        self.plant = Plant(s.model, s.profile, s.x0, s.dt, cfg.substeps, s.actuator, s.track)
        self.n_act = s.n_actuators
        self.n_steps = s.n_steps
        self.guard = CommandGuard(self.n_act, cfg.command_limit_n, cfg.watchdog_s)
        self.stats = LoopStats(cfg.rate_hz)
        # one controller obeyed (fault 'stranger'), fallback episodes, divergence stop
        self.sources = CommandSources(cfg.controller_node_name,
                                      getattr(transport, 'lookup_publisher', None),
                                      takeover_s=cfg.watchdog_s)
        self.episodes = FallbackEpisodes(s.dt)
        self.divergence_monitor = DivergenceMonitor(
            s.params.flange.delta, 1e-3 * cfg.derailment_margin_mm, cfg.derailment_hold_s, s.dt)
        self.divergence = None
        self.max_applied_age = 0.0  # oldest command handed to the actuator [s]
        yd = s.params.yaw_damper
        self._damper = (yd.c_y1, yd.c_y2, yd.v_y0, yd.h_y)
        self.saturation_steps = 0
        self.lost = False  # lockstep: a timeout happened and no answer came since
        self.wait_commands = True
        self.done = False
        self.finished = False
        self.k = 0
        self._answered = -1  # newest seq any command (valid or not) answered
        self._published = -1  # newest seq published
        self._pub_time = np.full(RING, np.nan)
        self._pub_seq = np.full(RING, -1, dtype=np.int64)
        self._t0 = None
        self._next_diag = 0.0
        self._next_progress = 0.0
        self._work_est = 1e-4
        self._cpu0 = None
        self._wall0 = None
        self.slips = 0
        self._t_run_end = None
        self._cpu_run_end = None
        self.m: Measurement = self.plant.measure()
        transport.prepare(self.m, False)
        self._warm_up()

    @property
    def model(self):
        return self.setup.model

    def _warm_up(self) -> None:
        """Run every code path of a step once on a copy (numba loads its cached kernels on the
        first call: ~5 ms that must not land in the first control period)."""
        twin = copy.deepcopy(self.plant)
        if self.n_act:
            f = passive_damper_force(np.zeros(self.n_act), *self._damper)
            twin.apply_command(f, twin.t)
            twin.actuator.input_at(twin.t)
        twin.advance()
        twin.measure()
        g = CommandGuard(self.n_act, self.cfg.command_limit_n, self.cfg.watchdog_s)
        g.offer(0, [0.0] * self.n_act, 0.0, 0.0, 0)
        g.select(0.0)
        self.stats.summary()
        LoopStats(self.cfg.rate_hz).summary()

    # --- the network side ---------------------------------------------------------------------
    def _publish(self) -> float:
        k = self.k
        t = time.perf_counter()
        self.transport.publish(k)
        self._published = k
        i = k % RING
        self._pub_time[i] = t
        self._pub_seq[i] = k
        return t

    def on_command(self, seq: int, forces, now: float | None = None, source=None,
                   sender: str | None = None):
        """A received ActuatorCommand answering state ``seq`` from writer ``source`` (its
        GID; None: unknown) that names node ``sender`` as its author; returns the guard's
        verdict (None when the run is over, or the writer is not the controller: neither
        applied nor offered to the guard)."""
        if self.finished:
            return None
        if source is not None:
            n = len(self.sources.strangers)
            if not self.sources.admit(source, time.perf_counter() if now is None else now,
                                      sender):
                if len(self.sources.strangers) > n:
                    self.transport.log('warning', 'actuator_command from a stranger ignored: '
                                                  f'{self.sources.stranger_names()} (obeyed: '
                                                  f'{self.sources.controller_name})')
                return None
        now = time.perf_counter() if now is None else now
        seq = int(seq)
        if self._answered < seq <= self._published:
            self._answered = seq
        i = seq % RING
        t_pub = self._pub_time[i] if self._pub_seq[i] == seq else math.nan
        if not math.isnan(t_pub):
            self.stats.round_trip(now - t_pub)
        if self.realtime:
            t_origin = t_pub if not math.isnan(t_pub) else -math.inf
            verdict = self.guard.offer(seq, forces, t_origin, now, self._published)
        else:
            verdict = self.guard.offer(seq, forces, seq * self.dt, self.k * self.dt,
                                       self._published)
            if self.lost:  # the controller is back: wait for it again
                self.lost = False
        if verdict.accepted:
            self.episodes.note_command(self.k)
        if verdict.rejected:
            self.transport.log('warning', f'command seq {seq} rejected ({verdict.status}): '
                                          f'{verdict.detail}')
        return verdict

    # --- the loop -------------------------------------------------------------------------------
    def start(self) -> None:
        # everything allocated so far (numpy, scipy, numba, rclpy) leaves the cyclic GC's
        # generations: no multi-millisecond full collections inside the loop
        gc.collect()
        gc.freeze()
        self._t0 = time.perf_counter()
        self._wall0 = self._t0
        self._cpu0 = time.process_time()
        self._next_diag = self._t0 + 1.0 / self.cfg.diagnostics_rate_hz
        self._next_progress = self._t0 + PROGRESS_PERIOD_S

    def step(self) -> bool:
        """One cycle (publish state k, collect the answer, apply, advance). False when done."""
        if self.done:
            return False
        if self._t0 is None:
            self.start()
        if self.n_steps is not None and self.k >= self.n_steps:
            self.finish()
            return False
        if self.realtime:
            self._cycle_realtime()
        else:
            self._cycle_lockstep()
        return not self.done

    def diagnostics_due(self, now: float) -> bool:
        return now >= self._next_diag

    def _cycle_lockstep(self) -> None:
        k = self.k
        t_pub = self._publish()
        if self.wait_commands:
            limit = min(self.cfg.lockstep_timeout_s, LOST_PROBE_S) if self.lost \
                else self.cfg.lockstep_timeout_s
            t_lim = t_pub + limit
            while self._answered < k:
                now = time.perf_counter()
                if now >= t_lim or not self.transport.ok():
                    break
                self.transport.spin(t_lim - now)
            if self._answered < k:
                if not self.lost:
                    self.transport.log('warning', f'lockstep: no answer for step {k} within '
                                                  f'{limit:g} s; fallback')
                self.guard.note_timeout()
                self.stats.missed()
                self.lost = True
        self._apply_and_advance(self.k * self.dt)
        t_end = time.perf_counter()
        self.stats.unpaced_cycle(t_pub, t_end)
        if t_end >= self._next_diag:
            self.transport.diagnostics()

    def _cycle_realtime(self) -> None:
        k = self.k
        period = self.dt
        deadline = self._t0 + k * period
        now = time.perf_counter()
        if now - deadline > 10 * period:  # a long stall: re-anchor instead of a burst
            self.slips += 1
            self._t0 += (now - deadline)
            deadline = now
            self.stats.break_chain()
        # idle (sleep in the transport, serving late commands) until IDLE_WAKE_MARGIN_S before
        # the deadline, then poll it: a sleep can end 100 us or more after its timeout
        margin = IDLE_WAKE_MARGIN_S
        while True:
            now = time.perf_counter()
            rest = deadline - now
            if rest <= 0.0:
                break
            self.transport.spin(rest - margin if rest > margin else 0.0)
        t_pub = self._publish()
        # wait for the answer to k while the cycle's budget lasts (the same sleep, then poll)
        budget_end = deadline + period - self._work_est - min(1e-4, 0.1 * period)
        if self.n_act:
            while self._answered < k:
                now = time.perf_counter()
                rest = budget_end - now
                if rest <= 0.0:
                    self.stats.missed()
                    break
                self.transport.spin(rest - ANSWER_WAKE_MARGIN_S
                                    if rest > ANSWER_WAKE_MARGIN_S else 0.0)
        t_sel = time.perf_counter()
        self._apply_and_advance(t_sel)
        t_end = time.perf_counter()
        work = t_end - t_sel
        # decaying maximum of the step's own work, capped so that one preempted cycle does
        # not shrink the command budget of the following hundreds of cycles
        self._work_est = min(max(0.99 * self._work_est, work), 0.3 * period)
        self.stats.cycle(deadline, t_pub, t_end)
        nxt = deadline + period
        if t_end >= self._next_diag and nxt - t_end > 0.4 * period:
            self.transport.diagnostics()

    def _apply_and_advance(self, t_now: float) -> None:
        """Fail-safe selection, actuator, one plant step, next measurement and message."""
        plant = self.plant
        if self.n_act:
            sel = self.guard.select(t_now)
            change = self.episodes.update(self.k, sel.fallback, sel.reason)
            if change == 'enter':
                self.transport.log('warning', f'fallback at step {self.k} ({sel.reason})')
            elif change == 'exit':
                r = self.episodes.last_recovery_s
                self.transport.log('event', f'active control again at step {self.k} after '
                                           f'{self.episodes.last_duration_s:.3f} s in fallback; '
                                           f'recovery {"-" if r is None else f"{r:.3f} s"} '
                                           f'after valid commands returned')
            if sel.fallback:
                if self.cfg.fallback_mode == 'damper':
                    f = passive_damper_force(self.m.stroke_rate, *self._damper)
                else:
                    f = np.zeros(self.n_act)
                plant.apply_command(f, plant.t)
            else:
                # the age of what reaches the actuator: never beyond the watchdog (reported)
                age = t_now - self.guard.held_origin
                if age > self.max_applied_age:
                    self.max_applied_age = age
                if sel.fresh:
                    plant.apply_command(sel.forces, plant.t)
            u = plant.actuator.input_at(plant.t)
            if np.any(np.abs(u) >= plant.actuator.F_max):
                self.saturation_steps += 1
        plant.advance()
        self.k = plant.k
        self.m = plant.measure()
        self.transport.prepare(self.m, self.guard.in_fallback)
        # relative to the rail: on irregular track the wheelset follows the alignment, the
        # flange (and derailment) is about y - y_t
        y_t = plant.track_offsets()
        rel = self.m.wheelset_lateral if y_t is None else (
            np.ravel(self.m.wheelset_lateral) - y_t)
        d = self.divergence_monitor.update(self.k, plant.t, plant.x, rel)
        if d is not None:
            self.divergence = d
            self.transport.log('error', d.status_line())
            self.finish()

    def finish(self) -> None:
        """Publish the last state (seq = n_steps) and mark the run done."""
        if self.finished:
            return
        self._publish()
        self._t_run_end = time.perf_counter()
        self._cpu_run_end = time.process_time()
        self.finished = True
        self.done = True

    # --- figures --------------------------------------------------------------------------------
    def report(self, newest: int | None = None) -> dict:
        """Loop, fail-safe and actuator figures (the content of /diagnostics, as numbers)."""
        s = self.stats.summary(newest)
        t1 = self._t_run_end if self._t_run_end is not None else time.perf_counter()
        c1 = self._cpu_run_end if self._cpu_run_end is not None else time.process_time()
        wall = t1 - self._wall0 if self._wall0 else math.nan
        cpu = c1 - self._cpu0 if self._cpu0 is not None else math.nan
        s.update({
            'model': self.cfg.model,
            'clock_mode': self.cfg.clock_mode,
            'step': self.k,
            'sim_time_s': self.plant.t,
            'wall_time_s': wall,
            'loop_rate_hz': self.k / wall if wall and wall > 0 else math.nan,
            'cpu_share': cpu / wall if wall and wall > 0 else math.nan,
            'fallback': self.guard.in_fallback,
            'fallback_reason': self.guard.fallback_reason if self.guard.in_fallback else '',
            'saturation_time_s': self.saturation_steps * self.dt,
            'slips': self.slips,
            'guard': self.guard.counters.as_dict(),
            'fallback_episodes': self.episodes.report(self.k),
            'command_sources': self.sources.report(),
            'divergence': None if self.divergence is None else {
                'kind': self.divergence.kind, 'step': self.divergence.step,
                't': self.divergence.t, 'detail': self.divergence.detail,
                'exit_code': self.divergence.exit_code},
            'max_abs_wheelset_lateral_m': self.divergence_monitor.max_abs_y,
            'max_applied_command_age_s': self.max_applied_age,
        })
        return s

    def diagnostic_status(self) -> tuple[str, str, list[tuple[str, str]]]:
        """(level 'OK' | 'WARN', message, [(key, value), ...]) over the newest window."""
        now = time.perf_counter()
        self._next_diag = now + 1.0 / self.cfg.diagnostics_rate_hz
        window = int(self.cfg.rate_hz / self.cfg.diagnostics_rate_hz)
        r = self.report(newest=window)
        g = r['guard']
        src = r['command_sources']
        ep = r['fallback_episodes']
        if self.divergence is not None:
            level, message = 'ERROR', self.divergence.status_line()
        elif r['fallback']:
            level, message = 'WARN', f'fallback ({r["fallback_reason"]})'
        elif src['stranger_publishers']:
            level, message = 'WARN', 'stranger on actuator_command (ignored)'
        elif self.realtime and r['on_time_share'] < 0.999:
            level, message = 'WARN', 'cycles late'
        else:
            level, message = 'OK', 'ok'

        def us(x):
            return f'{1e6 * x:.1f}'

        vals = [
            ('model', r['model']),
            ('clock_mode', r['clock_mode']), ('step', str(r['step'])),
            ('sim_time_s', f'{r["sim_time_s"]:.6f}'),
            ('loop_rate_hz', f'{r["loop_rate_hz"]:.1f}'),
            ('cycles_window', str(r['cycles'])),
            ('on_time_share', f'{r["on_time_share"]:.5f}'),
            ('overruns', str(r['overruns'])), ('slips', str(r['slips'])),
            ('missed_answers', str(r['missed_answers'])),
            ('period_jitter_p50_us', us(r['period_jitter_s']['p50'])),
            ('period_jitter_p99_us', us(r['period_jitter_s']['p99'])),
            ('period_jitter_max_us', us(r['period_jitter_s']['max'])),
            ('command_latency_p50_us', us(r['round_trip_s']['p50'])),
            ('command_latency_p99_us', us(r['round_trip_s']['p99'])),
            ('command_latency_max_us', us(r['round_trip_s']['max'])),
            ('fallback', str(r['fallback']).lower()), ('fallback_reason', r['fallback_reason']),
            ('fallback_entries', str(g['fallback_entries'])),
            ('fallback_steps', str(g['fallback_steps'])),
            ('commands_accepted', str(g['accepted'])),
            ('commands_rejected', str(g['rejected_total'])),
            ('lockstep_timeouts', str(g['timeouts'])),
            ('saturation_time_s', f'{r["saturation_time_s"]:.4f}'),
            ('cpu_share', f'{r["cpu_share"]:.3f}'),
        ]
        vals += [(f'rejected_{k}', str(v)) for k, v in g['rejected'].items()]

        def sec(x):
            return '' if x is None else f'{x:.4f}'

        vals += [
            ('fallback_episodes', str(ep['episodes'])),
            ('fallback_longest_s', sec(ep['longest_s'])),
            ('fallback_last_recovery_s', sec(ep['last_recovery_s'])),
            ('controller', src['controller']),
            ('stranger_publishers', str(src['stranger_publishers'])),
            ('stranger_commands', str(src['stranger_commands'])),
            ('strangers', self.sources.stranger_names()),
            ('divergence', '' if self.divergence is None else self.divergence.kind),
        ]
        if now >= self._next_progress and self._t0 is not None and not self.done:
            self._next_progress = now + PROGRESS_PERIOD_S
            of = f'/{self.n_steps} ({100.0 * self.k / self.n_steps:.0f} %)' if self.n_steps \
                else ''
            self.transport.log('info', f'step {self.k}{of}: t = {self.plant.t:.1f} s, '
                                       f'V = {3.6 * self.plant.speed():.1f} km/h, '
                                       f'y_lead = {1e3 * self.m.y_lead:+.2f} mm, '
                                       f'{r["loop_rate_hz"]:.0f} steps/s, fallback steps '
                                       f'{g["fallback_steps"]}, on time (last window) '
                                       f'{100 * r["on_time_share"]:.2f} %')
        return level, message, vals

    def summary_line(self) -> str:
        """The end-of-run log line."""
        s = self.stats.summary()
        g = self.guard.counters
        return (f'run ended at step {self.k} (t = {self.plant.t:.3f} s): '
                f'{s["cycles"]} cycles, on time {100 * s["on_time_share"]:.2f} %, '
                f'overruns {s["overruns"]}, round trip p50/p99 '
                f'{1e3 * s["round_trip_s"]["p50"]:.3f}/{1e3 * s["round_trip_s"]["p99"]:.3f} ms, '
                f'fallback entries {g.fallback_entries} ({g.fallback_steps} steps), '
                f'rejected {g.rejected_total}, timeouts {g.timeouts}, fallback episodes '
                f'{self.episodes.count} (longest {self.episodes.longest_s:.3f} s), strangers '
                f'{len(self.sources.strangers)} ({self.sources.stranger_commands} commands '
                f'ignored)' + ('' if self.divergence is None
                               else '; ' + self.divergence.status_line()))


def report_json(report: dict) -> str:
    """The end-of-run report as JSON: a figure that does not exist (no round trips yet: NaN)
    is null, since NaN is not JSON."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, np.generic):
            return clean(v.item())
        return v
    return json.dumps(clean(report), indent=1, default=str)
