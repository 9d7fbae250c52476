"""LinkFaults: the relay's drop and delay model (docs/reliability.md)."""

import pytest

from hunting_control.link_faults import LinkFaults


def test_no_faults_is_a_wire():
    lk = LinkFaults()
    assert all(lk.offer(i, 0.0) for i in range(10))
    assert lk.due(0.0) == list(range(10))


def test_bursts_and_random_drops_are_seeded():
    def pattern(seed):
        lk = LinkFaults(drop=0.1, burst_every=100, burst_len=10, seed=seed)
        return [lk.offer(i, 0.0) for i in range(1000)], lk.stats
    a, sa = pattern(3)
    b, _ = pattern(3)
    c, _ = pattern(4)
    assert a == b and a != c
    assert sa.dropped_burst == 100 and not any(a[90:100]) and not any(a[990:1000])
    assert 50 < sa.dropped_random < 130
    d = LinkFaults(drop=0.1, burst_every=100, burst_len=10, seed=3)
    assert [d.offer(i, 0.0, seq=i) for i in range(1000)] == a  # seq = offer count: the same


def test_bursts_follow_the_seq_when_items_are_skipped():
    """A loaded relay receives every 7th state only: the bursts still fall on seq 960-999,
    1960-1999, ... (counted by offers, none would come in 655 offers, as in a loaded CI run)."""
    lk = LinkFaults(burst_every=1000, burst_len=40)
    seqs = list(range(0, 3000, 7))
    kept = {k for k in seqs if lk.offer(k, 0.0, seq=k)}
    lost = set(seqs) - kept
    assert lost == {k for k in seqs if k % 1000 >= 960}
    assert lk.stats.dropped_burst == len(lost) > 0 and lk.stats.offered == len(seqs)


def test_delay_jitter_keeps_order():
    lk = LinkFaults(delay_s=0.005, jitter_s=0.003, seed=1)
    for i in range(100):
        lk.offer(i, i * 1e-3)
    assert lk.due(0.0049) == []
    got = lk.due(1.0)
    assert got == list(range(100))


@pytest.mark.parametrize('kw, key', [({'drop': 1.5}, 'drop'), ({'delay_s': -1.0}, 'delay_s'),
                                     ({'burst_len': -1}, 'burst_len'),
                                     ({'jitter_s': float('nan')}, 'jitter_s')])
def test_invalid_settings_name_the_key(kw, key):
    with pytest.raises(ValueError, match=key):
        LinkFaults(**kw)
