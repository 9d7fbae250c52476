"""``hunting bag info|analyse|plot|repair``: recorded runs (rosbag2 layout, MCAP).

    hunting bag info runs/demo-x/passive/passive_bag        # topics, counts, completeness
    hunting bag analyse BAG [--json]                          # deceleration-method figures
    hunting bag plot BAG [-o out.png]                         # speed, y_lead, frame acc, force
    hunting bag repair BAG                                    # after a killed recorder

Registered in the ``hunting`` CLI through ``cli.SUBCOMMAND_MODULES``.
"""

from __future__ import annotations

import json
from pathlib import Path


def _cmd_info(a) -> int:
    from . import bag

    info = bag.info(a.bag)
    if a.json:
        print(json.dumps(info, indent=2, default=str))
        return 0
    print(f"bag:       {info['bag']}")
    print(f"messages:  {info['message_count']} over {info['duration_s']:.3f} s (receive time)")
    for f in info["files"]:
        state = "complete" if f["complete"] else (
            f"NO SUMMARY (killed recorder?): read {f['messages']} messages up to byte "
            f"{f['readable_bytes']} of {f['size']}; run 'hunting bag repair'")
        print(f"file:      {f['path']} ({f['size']} bytes, {state})")
    if info.get("metadata_yaml") is False:
        print("metadata:  metadata.yaml missing (run 'hunting bag repair')")
    for t, d in info["topics"].items():
        print(f"  {t:28s} {d['type']:42s} {d['count']:8d}")
    s = info.get("recorder_summary")
    if s:
        for t in s.get("seq_checked", []):
            r = s["topics"][t]["seq"]
            print(f"  seq check {t}: received {r['received']}, expected {r['expected']}, "
                  f"missing {r['missing']}")
        print(f"  recorder lossless: {s.get('lossless')}")
    return 0


def _cmd_analyse(a) -> int:
    from .deceleration import analyse_bag

    res, meta = analyse_bag(a.bag, threshold=a.threshold * 1e-3)
    d = res.as_dict()
    d["bag"] = meta
    if a.json:
        print(json.dumps(d, indent=2))
        return 0
    crit = (f"{res.critical_speed_kmh:.1f} km/h (decay at t = {res.t_decay_s:.2f} s)"
            if res.found else "not found")
    print(f"bag:             {a.bag} ({meta['counts'].get('/vehicle_state', 0)} states, seq "
          f"{meta['seq_first']}..{meta['seq_last']}, {meta['seq_discontinuities']} gaps)")
    print(f"speed:           {res.speed_start_kmh:.1f} -> {res.speed_end_kmh:.1f} km/h in "
          f"{res.duration_s:.1f} s")
    print(f"critical speed:  {crit}")
    if res.frequency_hz is not None:
        print(f"hunting freq.:   {res.frequency_hz:.2f} Hz (zero crossings), "
              f"{res.frequency_spectral_hz or float('nan'):.2f} Hz (spectrum)")
    if res.hunting_amplitude_mm is not None:
        print(f"hunting ampl.:   {res.hunting_amplitude_mm:.2f} mm (y_lead envelope)")
    print(f"frame acc.:      {res.acc_band_peak_g:.2f} g band-limited 0.5-10 Hz, "
          f"{res.acc_raw_peak_g:.2f} g raw")
    print("0.8 g alarm:     " + (f"yes, down to {res.alarm_lowest_speed_kmh:.0f} km/h"
                                 if res.alarm else "no"))
    for n in res.notes:
        print(f"note:            {n}")
    return 0


def _cmd_plot(a) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from hunting_sim.signals import bandpass

    from . import bag
    from .deceleration import G, analyse

    b = bag.load(a.bag, ["/vehicle_state"])
    vs = b.vehicle_state
    if not vs:
        raise ValueError(f"{a.bag}: no vehicle_state")
    t = vs["t"]
    res = analyse(t, vs["speed"], vs["y_lead"], vs["acc_sensor"])
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(9, 9))
    ax[0].plot(t, vs["speed"] * 3.6)
    ax[0].set_ylabel("speed [km/h]")
    ax[1].plot(t, vs["y_lead"] * 1e3, lw=0.6)
    ax[1].set_ylabel("y_lead [mm]")
    ax[2].plot(t, vs["acc_sensor"] / G, lw=0.4, color="0.7", label="raw")
    if t.size > 30:
        ax[2].plot(t, bandpass(t, vs["acc_sensor"]) / G, lw=0.6, label="0.5-10 Hz")
    ax[2].axhline(0.8, color="r", ls="--", lw=0.8)
    ax[2].axhline(-0.8, color="r", ls="--", lw=0.8, label="0.8 g alarm")
    ax[2].set_ylabel("frame acc. [g]")
    ax[2].legend(loc="upper right", fontsize=8)
    f = vs["force"]
    if f.size and f.shape[1]:
        ax[3].plot(t, f[:, 0] / 1e3, lw=0.6)
    ax[3].set_ylabel("actuator force [kN]")
    ax[3].set_xlabel("simulation time [s]")
    if res.found:
        for x in ax:
            x.axvline(res.t_decay_s, color="k", lw=0.8, ls=":")
        ax[0].set_title(f"{Path(a.bag).name}: critical speed {res.critical_speed_kmh:.1f} km/h, "
                        f"{res.frequency_hz or np.nan:.2f} Hz")
    out = Path(a.output) if a.output else Path(a.bag) / "time_history.png"
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)
    return 0


def _cmd_repair(a) -> int:
    from . import bag

    s = bag.repair(a.bag)
    if not s.get("repaired"):
        print(f"{a.bag}: complete already, nothing to do")
        return 0
    print(f"{a.bag}: rewrote {s['mcap']} ({s['message_count']} messages) and metadata.yaml; "
          f"original kept as *.mcap.damaged")
    for t in s.get("seq_checked", []):
        r = s["topics"][t]["seq"]
        print(f"  {t}: seq {r['first_seq']}..{r['last_seq']}, missing {r['missing']}")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("bag", help="recorded runs: info, analyse, plot, repair",
                              description=__doc__)
    sub = p.add_subparsers(dest="bag_command", metavar="<bag command>", required=True)
    q = sub.add_parser("info", help="topics, counts, completeness, recorder seq check")
    q.add_argument("bag")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_cmd_info)
    q = sub.add_parser("analyse", aliases=["analyze"],
                       help="deceleration method: critical speed, frequency, 0.8 g alarm")
    q.add_argument("bag")
    q.add_argument("--threshold", type=float, default=0.5, help="decay threshold, mm")
    q.add_argument("--json", action="store_true")
    q.set_defaults(func=_cmd_analyse)
    q = sub.add_parser("plot", help="time histories to PNG")
    q.add_argument("bag")
    q.add_argument("-o", "--output", default=None, help="PNG path (default BAG/time_history.png)")
    q.set_defaults(func=_cmd_plot)
    q = sub.add_parser("repair", help="rebuild summary and metadata.yaml after a kill")
    q.add_argument("bag")
    q.set_defaults(func=_cmd_repair)
