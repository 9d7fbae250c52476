"""The ROS-free cores of the fault campaign (docs/reliability.md): which command publisher is
obeyed, the divergence criteria, fallback episode figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hunting_sim.command_sources import CommandSources, gid_key, graph_node_name, name_matches
from hunting_sim.divergence import DERAILMENT, NON_FINITE, DivergenceMonitor
from hunting_sim.fallback_episodes import FallbackEpisodes


def gid(i: int) -> dict:
    return {'implementation_identifier': 'rmw_fastrtps_cpp', 'data': bytes([i] * 16) + b'\0' * 8}


class Graph:
    """writer key -> node name; ``gone`` writers have left the graph."""

    def __init__(self, **names):
        self.names = {gid_key(gid(int(k[1:]))): v for k, v in names.items()}
        self.gone = set()
        self.calls = 0

    def __call__(self, key):
        self.calls += 1
        if key in self.gone or key not in self.names:
            return None, False
        return self.names[key], True


def test_gid_key_forms():
    assert gid_key(None) is None and gid_key({'data': None}) is None
    assert gid_key(gid(3)) == gid_key(list(range(0)) + [3] * 16) == bytes([3] * 16)
    assert gid_key(object()) is None


@pytest.mark.parametrize('wanted, name, ok', [
    ('controller', '/controller', True), ('controller', '/ns/controller', True),
    ('/ns/controller', '/ns/controller', True), ('/controller', '/ns/controller', False),
    ('controller', '/stranger', False), ('controller', None, False)])
def test_name_matches(wanted, name, ok):
    assert name_matches(wanted, name) is ok


def test_first_writer_is_obeyed_others_counted_and_named():
    g = Graph(w1='/controller', w2='/stranger')
    s = CommandSources('', g)
    assert s.admit(gid(1))
    for _ in range(50):
        assert not s.admit(gid(2))
        assert s.admit(gid(1))
    r = s.report()
    assert r['controller'] == '/controller' and r['stranger_commands'] == 50
    assert r['strangers'] == [{'node': '/stranger', 'gid': bytes([2] * 16).hex(),
                               'commands': 50, 'false_claim': ''}]
    assert g.calls <= 3, 'the graph is not read per command of a known writer'
    assert s.stranger_names() == '/stranger (50)'


def test_preset_and_named_controller():
    g = Graph(w1='/stranger', w2='/controller')
    s = CommandSources('controller', g)
    assert not s.preset(gid(1), '/stranger')
    assert not s.admit(gid(1)), 'the stranger answered first but is not the named node'
    assert s.admit(gid(2)) and s.controller_name == '/controller'
    assert not s.admit(gid(1))
    s2 = CommandSources('', Graph(w1='/controller', w2='/stranger'))
    assert s2.preset(gid(1), '/controller') and not s2.preset(gid(2), '/stranger')
    assert not s2.admit(gid(2)) and s2.admit(gid(1))


def test_restarted_controller_takes_over_only_when_the_old_writer_is_gone():
    g = Graph(w1='/controller', w2='/controller', w3='/stranger')
    s = CommandSources('', g)
    assert s.admit(gid(1))
    assert not s.admit(gid(2)), 'a second writer of the same name while the first lives'
    assert not s.admit(gid(3))
    g.gone.add(gid_key(gid(1)))  # the controller was killed; w2 is its restart
    assert not s.admit(gid(3)), 'a stranger never takes over'
    assert s.admit(gid(2)) and s.switches == 1
    assert not s.admit(gid(1))


def test_graph_placeholder_names_are_not_names():
    # rmw_fastrtps names a writer whose node list has not arrived yet with these placeholders
    assert graph_node_name('_NODE_NAMESPACE_UNKNOWN_', '_NODE_NAME_UNKNOWN_') is None
    assert graph_node_name('/', '') is None
    assert graph_node_name('/', 'controller') == '/controller'
    assert graph_node_name('/ns', 'controller') == '/ns/controller'


def test_restarted_controller_named_late_by_the_graph_still_takes_over():
    """CI saw it: the restarted controller's first commands came before the graph named its
    node; it stayed a stranger for the rest of the run (2,350 commands ignored)."""
    g = Graph(w1='/controller')
    s = CommandSources('', g, takeover_s=0.01)
    for k in range(100):
        assert s.admit(gid(1), k * 1e-3)
    t = 1.0  # the old controller silent for 0.9 s: killed
    for k in range(3):  # the new writer, not yet named by the graph
        assert not s.admit(gid(2), t + k * 1e-3)
    g.names[gid_key(gid(2))] = '/controller'  # the participant's node list arrives
    assert s.admit(gid(2), t + 3e-3), 'named now: the restart of the obeyed node'
    assert s.switches == 1 and s.report()['stranger_publishers'] == 0
    assert s.report()['last_takeover_wait_s'] == pytest.approx(3e-3)
    assert not s.admit(gid(1), t + 4e-3)


def test_restarted_controller_claiming_its_name_takes_over_at_its_first_command():
    """The sender field: the graph has not named the new writer yet (0 ms to > 4.4 s seen),
    its claim stands in, the takeover is immediate; the graph's name, when it comes, agrees."""
    g = Graph(w1='/controller')
    s = CommandSources('', g, takeover_s=0.01)
    for k in range(100):
        assert s.admit(gid(1), k * 1e-3, '/controller')
    t = 1.0
    assert s.admit(gid(2), t, '/controller'), 'the claim of the obeyed node, old writer silent'
    assert s.switches == 1 and s.report()['last_takeover_wait_s'] == 0.0
    assert not s.admit(gid(1), t + 1e-3, '/controller'), 'the old writer is not obeyed again'
    g.names[gid_key(gid(2))] = '/controller'
    assert all(s.admit(gid(2), t + k * 1e-3, '/controller') for k in range(2, 10))
    assert s.report()['false_claims'] == 0 and s.report()['controller'] == '/controller'


def test_claim_without_a_slash_is_fully_qualified():
    g = Graph(w1='/controller')
    s = CommandSources('', g, takeover_s=0.01)
    assert s.admit(gid(1), 0.0)
    assert s.admit(gid(2), 1.0, 'controller') and s.switches == 1


def test_a_false_claim_is_undone_when_the_graph_names_the_writer():
    """A stranger claiming the controller's name wins a takeover only until the graph names
    its node: then it is a stranger and the controller before it is the one obeyed again."""
    g = Graph(w1='/controller')
    s = CommandSources('', g, takeover_s=0.01)
    assert s.admit(gid(1), 0.0, '/controller')
    assert s.admit(gid(3), 1.0, '/controller'), 'not yet named: the claim stands in'
    g.names[gid_key(gid(3))] = '/impostor'
    assert not s.admit(gid(3), 1.001, '/controller'), 'the graph contradicts the claim'
    r = s.report()
    assert r['false_claims'] == 1 and r['controller_switches'] == 0
    assert r['controller'] == '/controller' and r['strangers'][0]['node'] == '/impostor'
    assert s.stranger_names() == '/impostor claiming /controller (1)'
    assert not s.admit(gid(3), 1.002, '/controller'), 'a stranger from then on'
    g.names[gid_key(gid(2))] = '/controller'
    assert s.admit(gid(2), 1.003, '/controller'), 'the real restart still takes over'
    assert s.report()['controller_switches'] == 1


def test_a_false_claim_against_a_named_writer_counts_and_is_a_stranger():
    g = Graph(w1='/controller', w3='/impostor')
    s = CommandSources('', g, takeover_s=0.01)
    assert s.admit(gid(1), 0.0)
    assert not s.admit(gid(3), 1.0, '/controller'), 'the graph already names it: no takeover'
    assert s.report()['strangers'][0]['node'] == '/impostor'
    assert s.report()['false_claims'] == 1
    assert s.report()['strangers'][0]['false_claim'] == '/controller'


def test_an_unnamed_writer_without_a_claim_still_waits_for_the_graph():
    g = Graph(w1='/controller')
    s = CommandSources('', g, takeover_s=0.01)
    assert s.admit(gid(1), 0.0)
    assert not s.admit(gid(2), 1.0, '')
    g.names[gid_key(gid(2))] = '/controller'
    assert s.admit(gid(2), 1.001, '') and s.switches == 1


def test_anonymous_commands_are_admitted():
    s = CommandSources()
    assert s.admit(None) and s.anonymous == 1


def test_derailment_needs_the_hold_time():
    m = DivergenceMonitor(8e-3, 2e-3, 0.02, 1e-3)
    x = np.zeros(6)
    for k in range(19):
        assert m.update(k, k * 1e-3, x, [[0.0, 10.5e-3]]) is None
    assert m.update(19, 0.019, x, [[0.0, 9e-3]]) is None  # back inside: the count restarts
    for k in range(20, 39):
        assert m.update(k, k * 1e-3, x, [[-10.1e-3, 0.0]]) is None
    d = m.update(39, 0.039, x, [[-10.1e-3, 0.0]])
    assert d.kind == DERAILMENT and d.step == 39 and d.exit_code == 3
    assert '10.10 mm' in d.detail and 'flange clearance 8.00 mm' in d.detail
    assert 'derailment at step 39' in d.status_line()
    assert m.update(40, 0.04, x, [[0.0, 0.0]]) is d


@pytest.mark.filterwarnings('ignore:overflow encountered')  # the 1e308 case, on purpose
@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_state_stops_at_once(bad):
    m = DivergenceMonitor(8e-3, 2e-3, 0.02, 1e-3)
    x = np.zeros(6)
    x[3] = bad
    d = m.update(5, 0.005, x, [[0.0, 0.0]])
    assert d.kind == NON_FINITE and d.exit_code == 4 and '1 non-finite' in d.detail
    big = np.full(6, 1e308)  # a finite state whose sum overflows is not non-finite
    assert DivergenceMonitor(8e-3, 2e-3, 0.02, 1e-3).update(0, 0.0, big, [[0.0]]) is None


def test_divergence_monitor_rejects_bad_limits():
    with pytest.raises(ValueError):
        DivergenceMonitor(0.0, 1e-3, 0.02, 1e-3)


def test_fallback_episodes():
    e = FallbackEpisodes(1e-3)
    flags = [False] * 10 + [True] * 30 + [False] * 10 + [True] * 5 + [False] * 5
    changes = []
    for k, f in enumerate(flags):
        if k == 35:
            e.note_command(k)
        changes.append(e.update(k, f, 'stale' if f else ''))
    assert changes.count('enter') == 2 and changes.count('exit') == 2
    r = e.report(len(flags))
    assert r['episodes'] == 2 and r['longest_s'] == pytest.approx(0.030)
    assert r['last_recovery_s'] == pytest.approx(0.005)  # from step 35 to the exit at 40
    assert r['list'][0] == {'start_step': 10, 'end_step': 40, 'reason': 'stale',
                            'duration_s': pytest.approx(0.03), 'recovery_s': pytest.approx(0.005)}
    assert r['list'][1]['recovery_s'] is None  # no command noted in that one
    e.update(100, True, 'no_command')
    assert e.report(400)['open'] and e.report(400)['longest_s'] == pytest.approx(0.3)


def test_restart_is_recognised_by_silence_not_the_graph():
    """A SIGKILLed participant stays in the DDS graph until its lease expires: with a clock,
    the restarted writer takes over once the old one has been silent beyond takeover_s."""
    g = Graph(w1='/controller', w2='/controller', w3='/stranger')
    s = CommandSources('', g, takeover_s=0.01)
    assert s.admit(gid(1), 0.0)
    assert not s.admit(gid(2), 0.005), 'the old writer spoke 5 ms ago'
    assert not s.admit(gid(3), 0.5)
    assert s.admit(gid(2), 0.5) and s.switches == 1  # old writer still "live" in the graph
    assert not s.admit(gid(1), 0.5005)


@pytest.mark.parametrize('name', ['hv3', 'full'])
def test_default_derailment_limit_spares_the_deceleration_methods_own_cycles(name):
    """The passive end-worn deceleration run from 400 km/h (make demo's passive run) hunts in
    flange contact; its cycles are the method's result, not a derailment: the default limit
    (flange clearance + derailment_margin_mm) must lie beyond the largest wheelset excursion.
    With the former 2 mm margin the full vehicle's 11.2 mm cycle was stopped."""
    from hunting_sim.closed_loop import deceleration_run
    from hunting_sim.sim_config import SimConfig
    from hunting_sim.speed_profile import DecelerationProfile
    from hunting_sim.vehicles import build_vehicle

    m = build_vehicle(name, wear='end-worn', bogie='passive')
    r = deceleration_run(m, DecelerationProfile(400.0, 2.5, 240.0), record_every=1)
    o = r.result.outputs
    keys = ('y_w1', 'y_w2', 'y_w3', 'y_w4') if name == 'full' else ('y_lead', 'y_trail')
    y_max = max(float(np.abs(np.asarray(o[k])).max()) for k in keys)
    cfg = SimConfig()
    limit = m.params.flange.delta + 1e-3 * cfg.derailment_margin_mm
    assert y_max > m.params.flange.delta  # the cycle does run in flange contact
    assert y_max < limit - 1e-3, (y_max, limit)
