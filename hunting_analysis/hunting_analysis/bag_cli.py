"""``hunting bag info|analyse|assess|compare|replay|resimulate|plot|repair``: recorded runs
(rosbag2, MCAP).

Registered in the ``hunting`` CLI through ``cli.SUBCOMMAND_MODULES``. Each handler returns an
exit code (:mod:`hunting_analysis.exit_codes`); a :class:`hunting_analysis.bag.BagError` carries
its own (2 bad input, 3 nothing usable) and is printed as one line by ``cli.main``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from datetime import datetime
from pathlib import Path

from hunting_control.exit_codes import epilog

from . import exit_codes
from .cli_args import output_directory

# the project's one exit-code table (hunting_control.exit_codes); for the bag commands: 3 =
# a gate failed (replay: a force difference above --tolerance-n, answers missing or of the
# wrong size, the controller under test died), 4 = nothing usable in the input (empty or not
# MCAP, no readable message, not a ROS 2 recording, no /vehicle_state)
EXIT_CODES = epilog()

BAG_HELP = ("bag directory (metadata.yaml + .mcap) or a single .mcap file")


def _sub(sub, name: str, summary: str, body: str, examples: list[str], **kw):
    import textwrap

    text = (textwrap.fill(summary[0].upper() + summary[1:] + ".", 88) + "\n\n"
            + textwrap.fill(body, 88) + "\n\nexamples:\n"
            + "\n".join(f"  {e}" for e in examples) + "\n\n" + EXIT_CODES)
    return sub.add_parser(name, help=summary, description=text,
                          formatter_class=argparse.RawDescriptionHelpFormatter, **kw)


def _threshold_mm(text: str) -> float:
    from .deceleration import validate_threshold

    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in mm, got {text!r}") from None
    try:
        validate_threshold(x * 1e-3)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).split(': ', 1)[1]) from None
    return x


def _number(unit: str, lo: float, hi: float, lo_open: bool):
    """argparse type: a finite number in [lo, hi] (or (lo, hi]) with its unit in messages."""
    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number in {unit}, got {text!r}") \
                from None
        if not math.isfinite(x) or x > hi or x < lo or (lo_open and x == lo):
            rule = f"{'>' if lo_open else '>='} {lo:g} and <= {hi:g} {unit}"
            raise argparse.ArgumentTypeError(f"must be finite, {rule}, got {text}")
        return x
    return parse


_tolerance = _number("N", 0.0, 1e7, lo_open=False)
_timeout = _number("s", 0.0, 600.0, lo_open=True)


def _param(text: str):
    from .processes import parse_parameter

    try:
        return parse_parameter(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


# ---------------------------------------------------------------------------------------------
# info


def _cmd_info(a) -> int:
    from . import bag

    info = bag.info(a.bag)
    if a.json:
        print(json.dumps(info, indent=2, default=str))
        return exit_codes.OK
    print(f"bag:       {info['bag']}")
    print(f"messages:  {info['message_count']} over {info['duration_s']:.3f} s (receive time)")
    for f in info["files"]:
        print(f"file:      {f['description']}")
        if f.get("profile") not in (None, "ros2"):
            print(f"           MCAP profile {f['profile']!r}, written by {f['library']!r}: not a "
                  "rosbag2 recording")
    for n in info["notes"]:
        print(f"note:      {n}")
    for t, d in info["topics"].items():
        enc = "" if tuple(d["encoding"]) == bag.ROS2_ENCODINGS else \
            f"  ({d['encoding'][0]}/{d['encoding'][1]}: not ROS 2)"
        print(f"  {t:28s} {d['type'] or '(no schema)':42s} {d['count']:8d}{enc}")
    s = info.get("recorder_summary")
    if s:
        for t in s.get("seq_checked", []):
            r = s["topics"][t]["seq"]
            print(f"  seq check {t}: received {r['received']}, expected {r['expected']}, "
                  f"missing {r['missing']}")
        print(f"  recorder lossless: {s.get('lossless')}")
    return exit_codes.OK


# ---------------------------------------------------------------------------------------------
# analyse, compare


def _metrics(bags: list[str], threshold_mm: float):
    from .run_metrics import compute

    out, names = [], []
    for b in bags:
        name = Path(b).name or str(b)
        while name in names:
            name += "'"
        names.append(name)
        m, vs = compute(b, threshold=threshold_mm * 1e-3, name=name)
        out.append((name, vs, m.as_dict()))
    return out


def _report(runs, out: str | None, title: str) -> str | None:
    if not out:
        return None
    from .bag_plots import all_figures
    from .bag_report import write_report

    figs = all_figures([(n, vs, m) for n, vs, m in runs], out)
    return str(write_report([m for _, _, m in runs], figs, out, title))


def _print_runs(runs) -> None:
    from .bag_report import notes, table

    for _, _, m in runs:
        for p in m["problems"]:
            print(f"INCOMPLETE: {p}")
    print(table([m for _, _, m in runs]))
    for n in notes([m for _, _, m in runs]):
        print(f"note: {n}")


def _analyse_and_report(a, bags: list[str], title: str, single: bool) -> int:
    runs = _metrics(bags, a.threshold)
    report = _report(runs, a.out, title)
    if a.json:
        d = dict(runs[0][2], report=report) if single else {
            "runs": [m for _, _, m in runs], "report": report}
        print(json.dumps(d, indent=2, default=str))
        return exit_codes.OK
    _print_runs(runs)
    if report:
        print(f"report: {report}")
    return exit_codes.OK


def _cmd_analyse(a) -> int:
    rc = _analyse_and_report(a, [a.bag], f"Recorded run {Path(a.bag).name}", single=True)
    if not a.json:
        from .bag_assess import assess_bag, summary_line
        try:
            print(summary_line(assess_bag(a.bag)))
        except ValueError as exc:  # too short or unusable for the assessment: say so
            print(f"stability assessment: not possible ({exc})")
    return rc


def _cmd_assess(a) -> int:
    from .bag_assess import cmd_assess
    return cmd_assess(a)


def _cmd_compare(a) -> int:
    if len(a.bags) < 2:
        raise ValueError("compare needs two or more bags ('hunting bag analyse' takes one)")
    return _analyse_and_report(a, a.bags, "Comparison of recorded runs", single=False)


# ---------------------------------------------------------------------------------------------
# replay


def _cmd_replay(a) -> int:
    from .replay import compare, parameter_plan, plan_from_bag, summary_text
    from .replay_node import controller_command, run

    plan = plan_from_bag(a.bag)
    params = parameter_plan(plan, a.params_file, dict(a.param), a.executable is not None)
    command = controller_command(a.executable, params)
    out = Path(a.out) if a.out else Path("runs") / datetime.now().strftime(
        "replay-%Y%m%d-%H%M%S")
    progress = (lambda s: print(s, file=sys.stderr, flush=True)) if a.json else print
    r = run(plan, params, command, mode=a.mode, out_dir=out, timeout_s=a.timeout,
            log=progress)
    res = compare(plan, r.replay_bag, mode=a.mode, tolerance_n=a.tolerance_n,
                  timeout_s=a.timeout, params=params, command=command,
                  controller_exit_code=r.controller_exit_code,
                  controller_died=r.controller_died, wall_s=r.wall_s)
    res.notes += r.notes
    d = res.as_dict()
    d["open_loop"] = True
    d["controller_log"] = str(r.log)
    (out / "replay.json").write_text(json.dumps(d, indent=2, default=str) + "\n")
    if a.json:
        print(json.dumps(d, indent=2, default=str))
    else:
        print(summary_text(res, plan))
        print(f"report:      {out / 'replay.json'}   controller log: {r.log}")
    return res.exit_code


def _cmd_resimulate(a) -> int:
    from .resimulate import resimulate, summary_text

    r = resimulate(a.bag, params_file=a.params_file, overrides=dict(a.param),
                   tolerance=a.tolerance, threshold=a.threshold * 1e-3)
    d = r.as_dict()
    if a.out:
        out = Path(a.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "resimulate.json").write_text(json.dumps(d, indent=2, default=str) + "\n")
        r.write_histories(out / "resimulated.parquet")
    if a.json:
        print(json.dumps(d, indent=2, default=str))
    else:
        print(summary_text(r))
        if a.out:
            print(f"report:      {Path(a.out) / 'resimulate.json'}, the resimulated states: "
                  f"{Path(a.out) / 'resimulated.parquet'}")
    return r.exit_code


# ---------------------------------------------------------------------------------------------
# plot, repair


def _cmd_plot(a) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from hunting_sim.signals import bandpass

    from . import bag
    from .deceleration import G, analyse

    b = bag.load(a.bag, ["/vehicle_state"])
    vs = bag.require_vehicle_state(b)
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
    else:
        ax[3].text(0.5, 0.5, "no actuators (passive bogie)", ha="center",
                   transform=ax[3].transAxes)
    ax[3].set_ylabel("actuator force [kN]")
    ax[3].set_xlabel("simulation time [s]")
    if res.found:
        for x in ax:
            x.axvline(res.t_decay_s, color="k", lw=0.8, ls=":")
        ax[0].set_title(f"{Path(a.bag).name}: critical speed {res.critical_speed_kmh:.1f} km/h, "
                        f"{res.frequency_hz or np.nan:.2f} Hz")
    out = Path(a.output) if a.output else (Path(a.bag) if Path(a.bag).is_dir() else Path(
        a.bag).parent) / "time_history.png"
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print(out)
    return exit_codes.OK


def _cmd_repair(a) -> int:
    from . import bag

    s = bag.repair(a.bag)
    if not s.get("repaired"):
        print(f"{a.bag}: complete already, nothing to do")
        return exit_codes.OK
    print(f"{a.bag}: rewrote {s['mcap']} ({s['message_count']} messages) and metadata.yaml; "
          f"originals kept as {', '.join(s['backups'])}")
    for r in s.get("read", []):
        if r["state"] != "complete":
            print(f"  read {r['path']}: {r['state']}, {r['messages']} messages up to byte "
                  f"{r['readable_bytes']} of {r['size']}")
    for t in s.get("seq_checked", []):
        r = s["topics"][t]["seq"]
        print(f"  {t}: seq {r['first_seq']}..{r['last_seq']}, missing {r['missing']}")
    return exit_codes.OK


# ---------------------------------------------------------------------------------------------


def _report_options(q) -> None:
    q.add_argument("--threshold", type=_threshold_mm, default=0.5, metavar="MM",
                   help="decay threshold on |y_lead|, mm; finite, > 0, <= 10 (default "
                        "%(default)s)")
    q.add_argument("--out", type=output_directory(), default=None, metavar="DIR",
                   help="write report.md, the figures and metrics.json here (default: none)")
    q.add_argument("--json", action="store_true", help="print the result as JSON")


def _controller_options(q) -> None:
    """BAG, --params-file and -p of the commands that re-run a recording's controller."""
    q.add_argument("bag", help=BAG_HELP)
    q.add_argument("--params-file", default=None, metavar="FILE",
                   help="ROS parameter YAML for the controller (node key 'controller' or "
                        "'/**'); default: the recorded gains")
    q.add_argument("-p", "--param", action="append", type=_param, default=[],
                   metavar="NAME:=VALUE", help="a controller parameter (repeatable; SI units, "
                   "e.g. k1:=6e6 [N/m], c1:=2e5 [N s/m], mode:=passive); replaces the recorded "
                   "ones")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bag", help="recorded runs: info, analyse, assess, compare, replay, resimulate, plot, "
                    "repair",
        description="Recorded runs (rosbag2 directories with MCAP storage, or single .mcap "
                    "files): what is in them, the deceleration-method figures, several runs "
                    "side by side, a replay into a controller under test, the run re-simulated in "
                    "closed loop (what-if gains), plots, repair after "
                    "a killed recorder. Speeds in km/h, everything else SI.\n\n" + EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="bag_command", metavar="<bag command>", required=True)

    q = _sub(sub, "info", "topics, counts, completeness, recorder seq check of a bag",
             "Reads every file to its end (the streaming reader: a truncated or corrupt file is "
             "read up to its last good record and says so). Foreign MCAP files (another "
             "profile, non-ROS encodings) are listed as such.",
             ["hunting bag info runs/demo-x/passive/passive_bag",
              "hunting bag info killed_bag/killed_bag_0.mcap --json"])
    q.add_argument("bag", help=BAG_HELP)
    q.add_argument("--json", action="store_true", help="print the result as JSON")
    q.set_defaults(func=_cmd_info)

    q = _sub(sub, "analyse", "deceleration method, forces, timing and the hunting alarm of "
             "one bag", "Critical speed, hunting frequency, decay (duration and time "
             "constant), band-limited and raw frame acceleration, the 0.8 g alarm, force and "
             "stroke RMS/peak, saturation and fallback time, loop timing and command latency "
             "from the recorded times, and the monitor's recorded alarm beside the same rule "
             "run here on the recorded samples. --out writes report.md with the figures (PNG "
             "and SVG) and metrics.json.",
             ["hunting bag analyse runs/demo-x/passive/passive_bag",
              "hunting bag analyse BAG --threshold 1.0 --out out/passive --json"],
             aliases=["analyze"])
    q.add_argument("bag", help=BAG_HELP)
    _report_options(q)
    q.set_defaults(func=_cmd_analyse)

    q = _sub(sub, "compare", "several recordings side by side: one table, overlay plots, "
             "report.md", "The figures of 'hunting bag analyse' for every bag, one column per "
             "run (passive against active, controller A against B, half against full "
             "vehicle); --out adds the overlay plots (displacement against speed, frame "
             "acceleration spectrum, spectrogram against speed) and report.md.",
             ["hunting bag compare runs/demo-x/passive/passive_bag runs/demo-x/active/active_bag",
              "hunting bag compare A B C --out out/compare --json"])
    q.add_argument("bags", nargs="+", metavar="BAG", help=BAG_HELP + "; two or more")
    _report_options(q)
    q.set_defaults(func=_cmd_compare)

    q = _sub(sub, "replay", "play a recording's states into a controller under test (open "
             "loop) and compare its answers with the recorded ones",
             "OPEN LOOP: the recorded states go out as they were; the plant does not react to "
             "the new forces. Runs in a DDS domain of its own. Without -p/--params-file the "
             "controller gets the gains the recorded controller ran with (its recorded "
             "/controller/parameters, changes included), and the replay must reproduce the "
             "recorded commands exactly. The answers are recorded to DIR/replay_bag; compared "
             "per actuator (max and RMS force difference), answers missing, late (timed: after "
             "the next state; lockstep: after --timeout), the first sample where they part. "
             "DIR/replay.json holds the result.",
             ["hunting bag replay runs/demo-x/active/active_bag",
              "hunting bag replay BAG -p k1:=4e6 -p c1:=1e5 --tolerance-n 500 --out out/r1",
              "hunting bag replay BAG --executable 'python my_controller.py' --mode timed"])
    _controller_options(q)
    q.add_argument("--executable", default=None, metavar="CMD",
                   help="controller under test (a command line; '--ros-args -p ...' is "
                        "appended); default: this project's 'controller'")
    q.add_argument("--mode", choices=("lockstep", "timed"), default="lockstep",
                   help="lockstep: each state waits for its answer; timed: the recorded "
                        "simulation-time spacing in real time (default %(default)s)")
    q.add_argument("--timeout", type=_timeout, default=2.0, metavar="S",
                   help="wait for one answer at most this long, s (default %(default)s)")
    q.add_argument("--tolerance-n", type=_tolerance, default=0.0, metavar="F",
                   help="largest force difference that passes, N (default %(default)s: the "
                        "commands must be identical)")
    q.add_argument("--out", type=output_directory(), default=None, metavar="DIR",
                   help="output directory (default runs/replay-<date>)")
    q.add_argument("--json", action="store_true", help="print the result as JSON")
    q.set_defaults(func=_cmd_replay)

    q = _sub(sub, "resimulate", "re-run a recording in closed loop, offline, from its recorded "
             "configuration: reproduce it, or try other gains (what-if)",
             "The recorded /simulator/parameters rebuild the run (model, wear or profiles, "
             "speed profile, initial displacement, actuator, track); the simulator's own loop "
             "runs it in lockstep with the stroke controller in this process (no DDS). Without "
             "-p/--params-file the controller has the recorded gains (/controller/parameters, "
             "changes re-applied): a lockstep recording must then be reproduced exactly "
             "(exit 3 if not); a real-time one is compared with the same run with every "
             "command on time. With -p/--params-file: the what-if, the loop closed. Printed: "
             "critical speed (km/h), hunting frequency, convergence, frame acceleration and "
             "fallback share of both, the largest difference per published field and the "
             "first seq where they part. --out DIR writes DIR/resimulate.json and the "
             "resimulated states, DIR/resimulated.parquet (one row per seq, SI).",
             ["hunting bag resimulate runs/demo-x/active/active_bag",
              "hunting bag resimulate BAG -p k1:=6e6 -p c1:=2e5      # what-if gains",
              "hunting bag resimulate BAG --tolerance 1e-9 --json --out out/resim"])
    _controller_options(q)
    q.add_argument("--tolerance", type=_number("of the field's range", 0.0, 1.0,
                                                lo_open=False), default=0.0, metavar="REL",
                   help="largest difference that counts as equal, relative to each field's "
                        "recorded range; 0 to 1 (default %(default)s: identical)")
    q.add_argument("--threshold", type=_threshold_mm, default=0.5, metavar="MM",
                   help="decay threshold on |y_lead| of the deceleration method, mm; finite, "
                        "> 0, <= 10 (default %(default)s)")
    q.add_argument("--out", type=output_directory(), default=None, metavar="DIR",
                   help="write resimulate.json and resimulated.parquet here (default: none)")
    q.add_argument("--json", action="store_true", help="print the result as JSON")
    q.set_defaults(func=_cmd_resimulate)

    q = _sub(sub, "assess", "running-stability assessment of one bag (bogie-frame lateral "
             "acceleration, EN 14363 / UIC 518 simplified method)",
             "Per speed (10 km/h bins) the rms limit (12 - m_b/5)/2 m/s^2, the largest sliding "
             "rms over 100 m (f0 +- 2 Hz) and its margin, the largest 0.5-10 Hz half-cycle "
             "peak and the longest run of peaks >= 8 m/s^2 (limit 6), beside the project's "
             "0.8 g alarm. Exit 3 when a criterion is exceeded, 0 when every speed passes, 4 "
             "when nothing usable (docs/contact.md section 6).",
             ["hunting bag assess runs/demo-x/passive/passive_bag",
              "hunting bag assess BAG --bogie-mass-t 3.2 --json"])
    q.add_argument("bag", help=BAG_HELP)
    q.add_argument("--bogie-mass-t", type=_number("t", 0.0, 59.9, lo_open=True), default=6.2,
                   metavar="T", help="bogie mass m_b [t] of the rms limit (default %(default)s: "
                   "frame 2.4 t + two wheelsets 1.9 t of the packaged parameters)")
    q.add_argument("--json", action="store_true", help="print the result as JSON")
    q.set_defaults(func=_cmd_assess)

    q = _sub(sub, "plot", "time histories of one bag to a PNG",
             "Speed, leading wheelset displacement, frame acceleration (raw and 0.5-10 Hz) and "
             "the first actuator's force against simulation time.",
             ["hunting bag plot runs/demo-x/active/active_bag",
              "hunting bag plot BAG -o out/active.png"])
    q.add_argument("bag", help=BAG_HELP)
    q.add_argument("-o", "--output", default=None,
                   help="PNG path (default BAG/time_history.png)")
    q.set_defaults(func=_cmd_plot)

    q = _sub(sub, "repair", "rebuild summary and metadata.yaml after a killed recorder",
             "Reads every readable record and writes a complete .mcap, metadata.yaml and "
             "recorder_summary.json; the originals are kept as *.damaged (then .damaged.1, "
             "...: an earlier backup is never overwritten). Refuses, changing nothing: files "
             "that are not MCAP, a recording that is not ROS 2, nothing readable.",
             ["hunting bag repair runs/killed_bag", "hunting bag info runs/killed_bag"])
    q.add_argument("bag", help="bag directory")
    q.set_defaults(func=_cmd_repair)
