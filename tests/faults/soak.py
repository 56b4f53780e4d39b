#!/usr/bin/env python3
"""Soak run: the dwarf_balance services in real time with the clip looped, for --minutes.

  ./vh soak [--minutes N] [--qos-set SET] [--realtime] [--json FILE]

Samples the resident memory (VmRSS) of each service every --sample-s seconds, prints a
timeline line per sample (states and commands per second, physics' deadline misses and
safe-hold entries, the controller's stale states, overruns, and the busiest threads of
each process in percent of a core; also in the JSON as "timeline"), and reads
every service's health counters (vh/system/health through vh-fault-watch). Prints a table:
RSS per service at start (after a warm-up of --warmup-s) and at the end and its growth,
physics steps, deadline misses of the command stream (DDS events), physics overruns and
the states the controller skipped, lost samples, LCP failures, safe-hold entries; and the acceptance of issue 16
(growth <= 1 MB per service, deadline misses <= 0.01 % of steps, no LCP failure, health
seen to the end). Beside the services runs vh-machine-probe (an idle 1 kHz thread per CPU at the
physics loop's priority, steal time): its late wake-ups are in the timeline, and physics' late
wake-ups, long iterations and command deadline misses are timed against its stalls (during
a stall, quiet, what chance alone gives; stalls.py, README "Soak"). Exit 1 when a service died, or an acceptance check failed (--check: all
but the deadline bound, which only a quiet machine meets; --check-deadlines: that too). Timings depend on the machine's load: say what else ran beside a number.
"""
import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from harness import Failure, MachineProbe, System  # noqa: E402
import stalls  # noqa: E402


# The health counters the timeline follows, per service (deltas per interval).
TIMELINE_COUNTERS = {
    "physics": ("steps", "commands_used", "command.deadline_missed", "safe_hold_entries", "safe_hold_steps",
                "overruns", "loop.long_iterations", "loop.late_wakes"),
    "controller": ("answered", "repeated", "stale_states", "states_skipped"),
}


# The machine probe's cumulative counts the timeline follows (deltas per interval).
PROBE_COUNTERS = ("late_500us", "late_1ms", "steal_ticks", "run_delay_us", "nivcsw")


def sample_point(s, el, probe):
    """What the timeline compares between two samples: the watcher's counts, the newest
    health counters, the machine probe's counts and each process's CPU time per thread name."""
    last = s.watch.last()
    return {
        "t": el, "mono": time.monotonic(), "states": last.get("states", 0), "commands": last.get("commands", 0),
        "health": {n: dict(s.watch.health.get(n, (0, "", {}))[2]) for n in TIMELINE_COUNTERS},
        "probe": probe.last(),
        "cpu": {n: s.thread_cpu_s(n) for n in s.SERVICES + ("watch",)},
    }


def interval(a, b):
    """One timeline row: rates, counter deltas and the busiest threads over [a, b]."""
    dt = max(b["mono"] - a["mono"], 1e-3)
    row = {"t_s": round(b["t"], 1), "t_mono_s": round(b["mono"], 3),
           "states_per_s": round((b["states"] - a["states"]) / dt, 1),
           "commands_per_s": round((b["commands"] - a["commands"]) / dt, 1)}
    for svc, names in TIMELINE_COUNTERS.items():
        for k in names:
            row[f"{svc}.{k}"] = b["health"][svc].get(k, 0) - a["health"][svc].get(k, 0)
    for k in PROBE_COUNTERS:
        row[f"probe.{k}"] = b["probe"].get(k, 0) - a["probe"].get(k, 0)
    busy = {}
    for proc, threads in b["cpu"].items():
        before = a["cpu"].get(proc, {})
        pct = {t: 100.0 * (v - before.get(t, 0.0)) / dt for t, v in threads.items()}
        busy[proc] = {"total_pct": round(sum(pct.values()), 1),
                      "top": [[t, round(v, 1)] for t, v in sorted(pct.items(), key=lambda x: -x[1])[:3]]}
    row["cpu"] = busy
    return row


def format_interval(row, rss_kb):
    cpu = "  ".join(f"{p} {c['total_pct']:.0f}% ({', '.join(f'{t} {v:.0f}' for t, v in c['top'][:2])})"
                    for p, c in row["cpu"].items())
    return (f"  {row['t_s']:7.0f} s  states/s {row['states_per_s']:.0f}  commands/s {row['commands_per_s']:.0f}"
            f"  used {row['physics.commands_used']}  misses {row['physics.command.deadline_missed']}"
            f"  safe {row['physics.safe_hold_entries']}/{row['physics.safe_hold_steps']} steps"
            f"  stale {row['controller.stale_states']}  skipped {row['controller.states_skipped']}"
            f"  overruns {row['physics.overruns']} (long {row['physics.loop.long_iterations']}, late wakes "
            f"{row['physics.loop.late_wakes']})  RSS MB " + " ".join(f"{n}={v / 1024:.1f}" for n, v in rss_kb.items())
            + f"\n           probe: late >= 0.5 ms {row['probe.late_500us']}, >= 1 ms {row['probe.late_1ms']}, steal "
            f"{row['probe.steal_ticks'] * 1000 // STEAL_HZ} ms, run-queue delay {row['probe.run_delay_us']} us, "
            f"involuntary switches {row['probe.nivcsw']}"
            + f"\n           cpu: {cpu}")


STEAL_HZ = os.sysconf("SC_CLK_TCK")  # /proc/stat's unit (USER_HZ)


def machine_stalls(res, a, probe, pr, physics_log, physics_series, t0):
    """Adds "machine_probe" and "stall_correlation" to res (and the probe's per-interval
    maximum to the timeline rows); returns the probe's consistency checks."""
    if pr is None:
        res["machine_probe"] = None
        return [("machine probe: wrote its results", False)]
    cpus = [t["cpu"] for t in pr["threads"]]
    st = pr["stalls"]
    any_cpu = stalls.stall_intervals(st, a.stall_us)
    every_cpu = stalls.every_cpu_intervals(st, a.stall_us, cpus) if pr["pinned"] else any_cpu
    threads = pr["threads"]
    res["machine_probe"] = {
        "seconds": pr["seconds"], "period_us": pr["period_us"], "threads": threads, "pinned": pr["pinned"],
        "realtime_requested": pr["realtime_requested"], "priority": pr["priority"],
        "periods": pr["periods"], "wakes": pr["wakes"], "late_at_least_us": pr["late_at_least_us"],
        "max_late_us": pr["max_late_us"], "steal_ms": pr["steal"]["ms"],
        "nivcsw": sum(t["nivcsw"] for t in threads), "run_delay_us": sum(t["run_delay_us"] for t in threads),
        "stall_time_ms": round(sum(l for _, l, _ in st) / 1e3, 3),
        "stalls_every_cpu": len(every_cpu),
        "stalls_every_cpu_max_ms": round(max([b - a_ for a_, b in every_cpu] or [0.0]) * 1e3, 3),
        "histogram": pr["histogram"], "stalls_recorded": len(st), "stalls": st[:10000],
    }
    for row in res["timeline"]:
        t1 = row["t_mono_s"]
        row["probe.max_late_us"] = round(max([l for t, l, _ in st if t1 - a.sample_s < t <= t1] or [0.0]), 1)
    t1 = pr["t_end_s"]
    loop, lost = stalls.parse_loop_events(physics_log)
    misses = stalls.health_buckets(physics_series, "command.deadline_missed")
    w = a.stall_window_ms * 1e-3
    corr = {"window_ms": a.stall_window_ms, "stall_min_us": a.stall_us, "t_from_s": round(t0, 3),
            "t_to_s": round(t1, 3), "loop_events_lost": lost}
    big = a.stall_us * 1e-6
    for name, ev in (("physics_late_wakes", [(x, y, 1) for x, y in loop["late"]]),
                     ("physics_late_wakes_over_stall_min", [(x, y, 1) for x, y in loop["late"] if y - x >= big - 1e-7]),
                     ("physics_long_iterations", [(x, y, 1) for x, y in loop["long"]]),
                     ("command_deadline_misses", misses)):
        corr[name] = {"any_cpu": stalls.correlate(ev, any_cpu, w, t0, t1),
                      "every_cpu": stalls.correlate(ev, every_cpu, w, t0, t1)}
    # physics' late wake-ups of a stall's size, each with its verdict, for a closer look
    corr["physics_late_wakes_over_stall_min_list"] = [
        [round(e, 6), round((e - b) * 1e6), stalls.overlaps(any_cpu, b, e, w), stalls.overlaps(every_cpu, b, e, w)]
        for b, e in loop["late"] if t0 <= e <= t1 and e - b >= big - 1e-7][:10000]
    res["stall_correlation"] = corr

    # Consistency: against this process's own clock, and between the probe's counters.
    exp = pr["seconds"] * 1e6 / pr["period_us"]
    late_hist = pr["late_at_least_us"]
    lw = res["physics_loop"]["late_wakes"]
    logged = sum(1 for x, y in loop["late"])
    return [
        ("machine probe: one thread per CPU, each ran", len(threads) >= 1 and all(t["wakes"] > 0 for t in threads)),
        ("machine probe: ran from its start to the soak's end (this clock)",
         probe.t_launch <= pr["t_start_s"] <= probe.t_launch + 5.0
         and probe.t_stop - 1.0 <= pr["t_end_s"] <= probe.t_exit),
        ("machine probe: periods of each thread = its duration / period within 2 %",
         all(abs(t["periods"] - exp) <= 0.02 * exp for t in threads)),
        ("machine probe: 0 <= late >= 1 ms <= late >= 0.5 ms <= wake-ups <= periods",
         all(0 <= t["late_1ms"] <= t["late_500us"] <= t["wakes"] <= t["periods"] for t in threads)),
        ("machine probe: its histogram agrees with its counters and its recorded stalls",
         late_hist["500"] == sum(t["late_500us"] for t in threads)
         and late_hist["1000"] == sum(t["late_1ms"] for t in threads)
         and (pr["record_us"] != 500 or len(st) + pr["stalls_dropped"] == late_hist["500"])
         and (pr["max_late_us"] >= 500) == (late_hist["500"] > 0)),
        ("physics: every late wake-up its health counted is in its log (with its time)", logged + lost >= lw),
    ]


def print_machine_stalls(res):
    mp, corr = res["machine_probe"], res.get("stall_correlation")
    if not mp:
        print("machine probe: no results")
        return
    th = mp["threads"]
    sched = f"SCHED_FIFO {mp['priority']}" if any(t["realtime_active"] for t in th) else "SCHED_OTHER"
    where = f"pinned to CPUs {', '.join(str(t['cpu']) for t in th)}" if mp["pinned"] else "unpinned"
    late = mp["late_at_least_us"]
    steal = ", ".join(f"{k} {v:.0f}" for k, v in mp["steal_ms"].items())
    print(f"machine probe: {len(th)} idle {mp['period_us']} us threads ({where}, {sched}), {mp['seconds']:.1f} s, "
          f"{mp['periods']} periods, {mp['wakes']} wake-ups: late >= 0.5 ms {late['500']}, >= 1 ms {late['1000']}, "
          f">= 5 ms {late['5000']}, >= 20 ms {late['20000']}, latest {mp['max_late_us'] / 1e3:.2f} ms; stalled on "
          f"every CPU at once {mp['stalls_every_cpu']} times (longest {mp['stalls_every_cpu_max_ms']:.2f} ms); "
          f"steal [ms] {steal}; the probe threads' involuntary switches {mp['nivcsw']}, run-queue delay "
          f"{mp['run_delay_us'] / 1e3:.1f} ms against {mp['stall_time_ms']:.1f} ms late in their wake-ups >= "
          f"{res['stall_correlation']['stall_min_us'] / 1e3:g} ms (the rest: outside the guest's scheduler)")
    print(f"during a machine stall (a probe wake-up >= {corr['stall_min_us'] / 1e3:g} ms late on any CPU, within "
          f"+-{corr['window_ms']:g} ms, after the warm-up) or with the machine quiet; what chance alone would put "
          f"during one (the share of the time the stalls cover); on every CPU at once:")
    for name, label in (("physics_late_wakes", "physics late wake-ups (> 0.25 ms)"),
                        ("physics_late_wakes_over_stall_min",
                         f"physics late wake-ups >= {corr['stall_min_us'] / 1e3:g} ms"),
                        ("physics_long_iterations", "physics long iterations"),
                        ("command_deadline_misses", "command deadline misses (100 ms health intervals)")):
        c = corr[name]
        print(f"  {label}: {c['any_cpu']['n']}: {c['any_cpu']['during_stall']} during a stall, "
              f"{c['any_cpu']['quiet']} quiet (chance {c['any_cpu']['expected_during_stall_by_chance']:g}, "
              f"{100 * c['any_cpu']['stall_time_share']:.2f} %); every CPU {c['every_cpu']['during_stall']} "
              f"(chance {c['every_cpu']['expected_during_stall_by_chance']:g}, "
              f"{100 * c['every_cpu']['stall_time_share']:.2f} %)"
              + (f"; the quiet ones at most {c['any_cpu']['quiet_longest_ms']:.2f} ms late"
                 if name.startswith("physics_late") and c['any_cpu']['quiet'] else ""))
    if corr["loop_events_lost"]:
        print(f"  ({corr['loop_events_lost']} physics loop events lost by its log: not timed)")


def main():
    ap = argparse.ArgumentParser(prog="./vh soak", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--bin", required=True)
    ap.add_argument("--root", default=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    ap.add_argument("--qos-set", default="local")
    ap.add_argument("--sample-s", type=float, default=10.0)
    ap.add_argument("--warmup-s", type=float, default=20.0)
    ap.add_argument("--json", default="")
    ap.add_argument("--title", default="soak", help="the name printed first (./vh bench realtime: 'bench realtime')")
    ap.add_argument("--realtime", action="store_true",
                    help="physics and the controller with --realtime (their loop threads SCHED_FIFO 80 and "
                         "mlockall, when permitted: root or CAP_SYS_NICE)")
    ap.add_argument("--check", action="store_true",
                    help="exit 1 when memory grows > 1 MB, an LCP fails or health is lost")
    ap.add_argument("--check-deadlines", action="store_true",
                    help="also exit 1 when deadline misses exceed 0.01 %% of steps (a quiet machine only)")
    ap.add_argument("--stall-us", type=float, default=500.0,
                    help="a machine stall: a probe wake-up at least this late [us] (default 500)")
    ap.add_argument("--stall-window-ms", type=float, default=5.0,
                    help="an event coincides with a stall within this much either side [ms] (default 5)")
    ap.add_argument("--probe-priority", type=int, default=None,
                    help="the probe's SCHED_FIFO priority with --realtime (default: the physics loop's, 80)")
    a = ap.parse_args()
    if a.minutes <= 0 or a.minutes > 24 * 60:
        print("soak: --minutes must be in (0, 1440]", file=sys.stderr)
        return 2
    total_s = a.minutes * 60.0
    s = System(a.root, a.bin, qos_set=a.qos_set, realtime=a.realtime)
    print(f"{a.title}: {a.minutes:g} min of dwarf_balance in real time (QoS set {a.qos_set}"
          f"{', SCHED_FIFO loops' if a.realtime else ''}, logs in {s.log_dir})", flush=True)
    rss = {n: [] for n in s.SERVICES}
    timeline = []
    rc = 0
    probe = None
    try:
        # every health sample (10 Hz): the deadline misses per 100 ms, for the probe
        s.start_all(watch_seconds=total_s + a.warmup_s + 120, latency_skip_s=a.warmup_s, health_every_s=0.05)
        probe = MachineProbe(a.bin, s.tmp, total_s + a.warmup_s + 60, a.realtime, a.probe_priority,
                             record_us=a.stall_us)
        t_start = time.monotonic()
        next_sample = t_start
        prev = None
        while time.monotonic() - t_start < a.warmup_s + total_s:
            s.check_alive()
            if not probe.alive():
                raise Failure(f"the machine probe exited ({probe.p.returncode}): {probe.tail()}")
            now = time.monotonic()
            if now >= next_sample:
                next_sample += a.sample_s
                el = now - t_start
                for n in s.SERVICES:
                    rss[n].append((el, s.rss_kb(n)))
                cur = sample_point(s, el, probe)
                if prev is not None:
                    row = interval(prev, cur)
                    timeline.append(row)
                    print(format_interval(row, {n: rss[n][-1][1] for n in s.SERVICES}), flush=True)
                prev = cur
            time.sleep(0.5)
        health = dict(s.watch.health)
        last_tick = s.watch.last()
        probe_res = probe.stop()
        s.stop()
        with open(os.path.join(s.log_dir, "physics.log"), errors="replace") as f:
            physics_log = f.readlines()
    except Failure as e:
        print(f"\nsoak: FAILED: {e}")
        try:
            if probe:
                probe.stop()
            s.stop()
        except Failure:
            pass
        return 1
    phys = health.get("physics", (0, "", {}))[2]
    ctl = health.get("controller", (0, "", {}))[2]
    steps = phys.get("steps", 0)
    misses = phys.get("command.deadline_missed", 0)
    rows = {}
    for n in s.SERVICES:
        after = [kb for t, kb in rss[n] if t >= a.warmup_s and kb > 0]
        start, end = (after[0], after[-1]) if after else (-1, -1)
        rows[n] = {"rss_start_kb": start, "rss_end_kb": end, "growth_kb": end - start}
    res = {
        "minutes": a.minutes, "qos_set": a.qos_set, "realtime": a.realtime, "rss": rows, "physics_steps": steps,
        "command_deadline_missed": misses,
        "deadline_miss_percent": 100.0 * misses / steps if steps else None,
        "physics_overruns": phys.get("overruns", 0), "controller_states_skipped": ctl.get("states_skipped", 0),
        "samples_lost": sum(v for h in health.values() for k, v in h[2].items() if k.endswith("samples_lost")),
        "lcp_failures": ctl.get("lcp_failures", 0), "safe_hold_entries": phys.get("safe_hold_entries", 0),
        "health_services": sorted(health),
        # every command after the warm-up: its wall time minus its newest target's
        "mocap_to_torque_latency_us": {k: last_tick.get(f"lat_{k}", 0) for k in ("n", "p50", "p99", "max")},
        "controller_compute_us": {k: last_tick.get(f"ctl_{k}", 0) for k in ("p50", "p99", "max")},
        "physics_loop": {k: phys.get(f"loop.{k}", 0) for k in ("long_iterations", "work_max_us", "late_wakes",
                                                               "wake_late_max_us")},
        "timeline": timeline,
    }
    probe_checks = machine_stalls(res, a, probe, probe_res, physics_log, s.watch.physics_series,
                                  t_start + a.warmup_s)
    print(f"\n| service | RSS start [MB] | RSS end [MB] | growth [kB] |\n|---|---|---|---|")
    for n, r in rows.items():
        print(f"| {n} | {r['rss_start_kb'] / 1024:.1f} | {r['rss_end_kb'] / 1024:.1f} | {r['growth_kb']} |")
    print(f"\nphysics steps {steps}, command deadline misses {misses} "
          f"({res['deadline_miss_percent'] if steps else float('nan'):.4f} %), overruns physics "
          f"{res['physics_overruns']}, controller states skipped {res['controller_states_skipped']}, samples lost "
          f"{res['samples_lost']}, LCP failures {res['lcp_failures']}, safe-hold entries "
          f"{res['safe_hold_entries']}, health from {', '.join(res['health_services'])}")
    pl = res["physics_loop"]
    print(f"physics loop: {pl['long_iterations']} iterations of more than half a period (longest "
          f"{pl['work_max_us']} us), {pl['late_wakes']} wake-ups a quarter period late (latest {pl['wake_late_max_us']} us)")
    print_machine_stalls(res)
    lat = res["mocap_to_torque_latency_us"]
    print(f"mocap-sample-to-torque latency over {lat['n']:.0f} commands: p50 {lat['p50'] / 1e3:.2f} ms, "
          f"p99 {lat['p99'] / 1e3:.2f} ms, max {lat['max'] / 1e3:.2f} ms; controller compute (state to command) "
          f"p50 {res['controller_compute_us']['p50']:.0f} us, p99 {res['controller_compute_us']['p99']:.0f} us, "
          f"max {res['controller_compute_us']['max']:.0f} us")
    checks = [
        ("memory growth <= 1 MB per service", all(r["growth_kb"] <= 1024 for r in rows.values())),
        ("deadline misses <= 0.01 % of steps", steps > 0 and misses <= 1e-4 * steps),
        ("deadline: mocap-sample-to-torque latency p99 <= 10 ms", lat["n"] > 0 and lat["p99"] <= 10e3),
        ("no LCP failure", res["lcp_failures"] == 0),
        ("health of physics and controller to the end", "physics" in health and "controller" in health),
    ] + probe_checks
    for label, ok in checks:
        print(f"  {'ok  ' if ok else 'FAIL'} {label.replace('deadline: ', '')}")
    res["checks"] = {label.replace("deadline: ", ""): ok for label, ok in checks}
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=2)
    gating = [ok for label, ok in checks if a.check_deadlines or not label.startswith("deadline")]
    if (a.check or a.check_deadlines) and not all(gating):
        rc = 1
    s.cleanup()
    return rc


if __name__ == "__main__":
    sys.exit(main())
