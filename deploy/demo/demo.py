#!/usr/bin/python3
"""vh demo: runs the paper's experiments end to end, each service its own process over DDS.

For every scenario in deploy/scenarios/<name>/scenario.yaml (and every variant of it, e.g.
with and without guides), this starts the services the scenario lists, plus the scenario
probe (a DDS observer), shows the probe's live progress, stops everything cleanly when the
clip is over, and writes to OUT/<scenario>/:
  <variant>.csv            time series (one row per physics step)
  <variant>.json           the probe's summary
  <variant>/<service>.log  each service's output
  *.png                    plots equivalent to the paper's figures
and OUT/summary.md, the table of acceptance numbers printed at the end.

Exit status: 0 when every acceptance check passed, 1 when one failed, 2 on a usage or
set-up error (a missing binary, a bad scenario file).
"""
import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ergo_report  # noqa: E402  the ergonomic probe, CSV, plots and summary rows (issue 18)
import snapshots  # noqa: E402  pictures of the avatar by the viewer's page (issue 15)

try:
    import yaml
except ImportError:  # pragma: no cover
    sys.exit("vh demo: python3-yaml is missing (./vh setup installs it)")

# The lockstep schedule of ./vh demo and of the scenario tests (--sequential, --pipelined).
DEFAULT_SCHEDULE = "sequential"

ALL = ["table_lean", "self_collision", "drill_guide", "dwarf_balance", "walk_cmu",
       # Real clips of ../shared/data/mocap (issue 13): each on three avatars.
       "walk_cmu_0601", "sidestep_cmu", "turn_left_cmu", "turn_right_cmu", "walk_xsens", "walk_mass",
       "balance_mass", "reach_vicon", "walk_cmu_markers", "walk_opensim", "squat_dart"]


class SetupError(Exception):
    pass


def log(msg):
    print(f"\033[1;34mdemo:\033[0m {msg}", file=sys.stderr, flush=True)


def load_scenario(root, name):
    path = os.path.join(root, "deploy", "scenarios", name, "scenario.yaml")
    if not os.path.isfile(path):
        raise SetupError(f"unknown scenario '{name}' ({path} not found); known: {', '.join(ALL)}")
    try:
        with open(path) as f:
            sc = yaml.safe_load(f)
    except yaml.YAMLError as e:
        raise SetupError(f"{path}: {e}")
    for key in ("variants", "duration_s"):
        if key not in sc:
            raise SetupError(f"{path}: missing key '{key}'")
    if "avatar" not in sc and "avatars" not in sc:
        raise SetupError(f"{path}: missing key 'avatar' (or 'avatars': a list of them)")
    avs = sc.get("avatars", [sc.get("avatar")])
    if not isinstance(avs, list) or not avs:
        raise SetupError(f"{path}: key 'avatars': expected a non-empty list of {{name, stature_m, mass_kg, sex}}")
    names = set()
    for i, av in enumerate(avs):
        if not isinstance(av, dict) or "stature_m" not in av or "mass_kg" not in av:
            raise SetupError(f"{path}: avatars[{i}]: expected {{name, stature_m, mass_kg, sex}}")
        if "avatars" in sc and not av.get("name"):
            raise SetupError(f"{path}: avatars[{i}]: missing 'name' (it names the runs: <variant>_<name>)")
        if av.get("name") in names:
            raise SetupError(f"{path}: avatars[{i}]: name '{av.get('name')}' used twice")
        names.add(av.get("name"))
    sc["_path"] = path
    sc["_dir"] = os.path.dirname(path)
    return sc


def expand(value, ctx):
    if isinstance(value, str):
        try:
            return value.format(**ctx)
        except (KeyError, IndexError, ValueError) as e:
            raise SetupError(f"bad placeholder in '{value}': {e} (known: {', '.join(sorted(ctx))})")
    if isinstance(value, list):
        return [expand(v, ctx) for v in value]
    if isinstance(value, dict):
        return {k: expand(v, ctx) for k, v in value.items()}
    return value


def deep_merge(base, over):
    """Returns base with the keys of over merged in, recursively (over wins)."""
    if not isinstance(base, dict) or not isinstance(over, dict):
        return over
    out = dict(base)
    for k, v in over.items():
        out[k] = deep_merge(base.get(k), v) if k in base else v
    return out


# Services that read vh/physics/state in lockstep, by binary, with the name they report
# on vh/system/health: physics waits for them (and the probe) before step 0.
STATE_READERS = {"vh-controller": "controller", "vh-mocap-gateway": "mocap_gateway"}


def lockstep_start(sc, variant, args):
    """The physics config's lockstep start barrier and run length for this run (issue 20):
    step 0 waits for every state reader of the run, and the run lasts duration_s."""
    services = variant.get("services", sc.get("services", []))
    after = [STATE_READERS[s["bin"]] for s in services if s.get("bin") in STATE_READERS]
    after.append("scenario_probe")
    return {"lockstep": {"start_after": after, "start_readers": len(after), "start_timeout_s": 120,
                         "schedule": args.schedule}}


def write_configs(sc, variant, vctx, args=None):
    """Expands each config template of the scenario (placeholders, variant overrides) into
    the variant's directory; adds cfg_<name> (the written path) to vctx. In lockstep the
    physics config also gets the start barrier and the run's length in steps."""
    templates = dict(sc.get("configs", {}))
    templates.update(variant.get("configs", {}))
    for cname, rel in templates.items():
        src = os.path.join(sc["_dir"], expand(rel, vctx))
        try:
            with open(src) as f:
                doc = yaml.safe_load(f) or {}
        except (OSError, yaml.YAMLError) as e:
            raise SetupError(f"{src}: {e}")
        doc = expand(doc, vctx)
        doc = deep_merge(doc, expand(variant.get("overrides", {}).get(cname, {}), vctx))
        if cname == "physics" and args is not None and not args.realtime:
            doc = deep_merge(doc, lockstep_start(sc, variant, args))
            step_s = float((doc.get("world") or {}).get("step_s", 0.001))
            doc["max_steps"] = int(round(float(vctx["duration_s"]) / step_s))
        if cname == "controller" and args is not None and not args.realtime:
            # The controller runs the schedule physics runs (it checks it on every state).
            doc = deep_merge(doc, {"node": {"lockstep_schedule": args.schedule}})
        dst = os.path.join(vctx["variant_dir"], f"{cname}.yaml")
        with open(dst, "w") as f:
            f.write(f"# generated by ./vh demo from {os.path.relpath(src, vctx['root'])}\n")
            yaml.safe_dump(doc, f, sort_keys=False)
        vctx[f"cfg_{cname}"] = dst


def stop(procs, grace_s=20.0):
    """SIGINT every process we started, then SIGKILL what is left after grace_s (a loaded
    machine needs seconds to tear down a DDS participant)."""
    for _, p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    deadline = time.time() + grace_s
    for _, p in procs:
        left = max(0.0, deadline - time.time())
        try:
            p.wait(timeout=left)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def run_variant(args, sc, variant, domain, ctx):
    name = sc["name"]
    vname = variant["name"]
    vdir = os.path.join(ctx["out_dir"], vname)
    os.makedirs(vdir, exist_ok=True)
    env = dict(os.environ)
    env["VH_DOMAIN_ID"] = str(domain)
    env.setdefault("VH_QOS_SET", args.qos_set)
    vctx = dict(ctx, variant=vname, variant_dir=vdir)
    procs = []
    write_configs(sc, variant, vctx, args)
    try:
        services = list(variant.get("services", sc.get("services", [])))
        if args.start_order == "reverse":
            services.reverse()
        for n, svc in enumerate(services):
            if n and args.start_delay > 0:
                time.sleep(args.start_delay)
            svc = expand(svc, vctx)
            exe = os.path.join(args.bin, svc["bin"])
            if not os.access(exe, os.X_OK):
                raise SetupError(f"{sc['_path']}: service '{svc['name']}': {exe} is not built")
            cmd = [exe] + [str(a) for a in svc.get("args", [])]
            if args.realtime and svc.get("mode_flag_realtime"):
                cmd += svc["mode_flag_realtime"]
            elif not args.realtime and svc.get("mode_flag_lockstep"):
                cmd += svc["mode_flag_lockstep"]
            if not args.realtime and svc.get("bin") == "vh-mocap-gateway":
                # Every sample reaches every targets reader: the gateway publishes its lead
                # at once, and a reader that matches later misses it (volatile durability);
                # waiting for the first reader only let the probe's satisfy it while the
                # controller starved for the next sample (a 5 s wait per step).
                readers = 2  # the controller and the scenario probe
                if args.snapshots_ok and "vh/mocap/targets" in snapshots.TOPICS:
                    readers += 1  # the recorder of the pictures
                if args.view:
                    readers += 1
                cmd += ["--wait-readers", "120", "--readers", str(readers)]
            logf = open(os.path.join(vdir, f"{svc['name']}.log"), "w")
            logf.write("$ " + " ".join(cmd) + "\n")
            logf.flush()
            procs.append((svc["name"], subprocess.Popen(cmd, stdout=logf, stderr=subprocess.STDOUT, env=env,
                                                        cwd=args.root)))
        # The same set of services as a launch file, to rerun it by hand: ./vh launch FILE
        launch = {"qos_set": args.qos_set, "domain": domain, "stop_timeout_s": 5, "services": [
            {"name": svc["name"], "binary": svc["bin"],
             "args": [str(a) for a in expand(svc, vctx).get("args", [])] +
                     list(expand(svc, vctx).get("mode_flag_realtime" if args.realtime else "mode_flag_lockstep", []))}
            for svc in services]}
        with open(os.path.join(vdir, "launch.yaml"), "w") as f:
            f.write(f"# {name}/{vname}: ./vh launch {os.path.join(vdir, 'launch.yaml')}\n")
            yaml.safe_dump(launch, f, sort_keys=False)
        csv = os.path.join(ctx["out_dir"], f"{vname}.csv")
        js = os.path.join(ctx["out_dir"], f"{vname}.json")
        probe = [os.path.join(args.bin, "vh-scenario-probe"), "--config", sc["_path"], "--urdf", ctx["urdf"],
                 "--csv", csv, "--json", js, "--scenario", f"{name}/{vname}", "--duration", str(sc["duration_s"]),
                 "--timeout", str(args.timeout)]
        if ctx.get("role_map"):
            probe += ["--role-map", ctx["role_map"]]
        if args.snapshots_ok:  # the run, recorded for its pictures
            procs.append(("record", snapshots.start_recorder(args.bin, vdir, env, args.root)))
        if args.view:  # the live viewer of the run: http://127.0.0.1:8765/
            procs.append(("viewer", snapshots.start_viewer(args.bin, vdir, env, args.root)))
        pr = subprocess.Popen(probe, env=env, cwd=args.root)
        ergo = ergo_report.start(args, sc, ctx, vdir, vname, env)
        # Watch: the probe ends the run; a service that dies first ends it too.
        failed = None
        while pr.poll() is None:
            for sname, p in procs:
                rc = p.poll()
                if rc is not None and rc != 0 and failed is None:
                    failed = f"service '{sname}' exited with status {rc} (see {vdir}/{sname}.log)"
            if failed:
                pr.send_signal(signal.SIGINT)
                break
            time.sleep(0.1)
        prc = pr.wait()
        ergo_summary = ergo_report.finish(ergo, vdir)
        stop(procs)
        for sname, p in procs:
            if p.returncode not in (0, -signal.SIGINT, 130) and failed is None:
                failed = f"service '{sname}' ended with status {p.returncode} (see {vdir}/{sname}.log)"
        summary = {}
        if os.path.isfile(js):
            with open(js) as f:
                summary = json.load(f)
        if prc != 0 and failed is None:
            failed = f"probe exited with status {prc}"
        summary["physics_digest"], summary["physics_timeouts"] = physics_digest(os.path.join(vdir, "physics.log"))
        summary["_failed"] = failed
        summary["_csv"] = csv
        summary["_ergo"] = ergo_summary
        return summary
    finally:
        stop(procs, grace_s=2.0)


def physics_digest(log_path):
    """(digest, lockstep timeouts) from the lines physics prints at its end ('state digest
    HEX over N steps a..b', '... N lockstep timeouts, ...'); None where missing."""
    digest, timeouts = None, None
    try:
        with open(log_path, errors="replace") as f:
            for line in f:
                i = line.find("state digest ")
                if i >= 0:
                    digest = line[i + len("state digest "):].strip()
                j = line.find(" lockstep timeouts")
                if j >= 0 and "physics:" in line:
                    try:
                        timeouts = int(line[:j].rsplit(",", 1)[-1].split()[-1])
                    except ValueError:
                        pass
    except OSError:
        pass
    return digest, timeouts


def states_off_schedule(res):
    """States the controller saw reached with another command than its lockstep schedule's."""
    return res.get("services", {}).get("controller", {}).get("counters", {}).get("states_off_schedule", 0)


def lockstep_faults(res):
    """(physics lockstep timeouts, controller target waits timed out) of a run."""
    phys = res.get("physics_timeouts")
    ctl = res.get("services", {}).get("controller", {}).get("counters", {}).get("target_waits_timed_out", 0)
    return (phys if phys is not None else 0, ctl)


def digest_row(res):
    """(value, ok) for the summary: physics' digest of the run, checked against the probe's."""
    phys = res.get("physics_digest")
    probe = res.get("digest", {})
    if not phys:
        return ("not reported by physics", False)
    hexv = phys.split()[0]
    if probe.get("complete") and probe.get("value") != hexv:
        return (f"{phys} (probe saw {probe.get('value')}: differs)", False)
    if not probe.get("complete"):
        return (f"{phys} (probe incomplete: {probe.get('gaps', '?')} gaps)", True)
    return (phys, True)


def read_csv(path):
    import csv
    cols = {}
    with open(path) as f:
        r = csv.DictReader(f)
        for row in r:
            for k, v in row.items():
                try:
                    cols.setdefault(k, []).append(float(v))
                except ValueError:
                    cols.setdefault(k, []).append(math.nan)
    return cols


def plot(sc, results, out_dir):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log("python3-matplotlib missing: no plots")
        return []
    pngs = []
    data = {v: read_csv(r["_csv"]) for v, r in results.items() if os.path.isfile(r.get("_csv", ""))}
    for fig_spec in sc.get("plots", []):
        fig, ax = plt.subplots(figsize=(7, 3.6), dpi=110)
        for v, cols in data.items():
            if fig_spec["y"] not in cols:
                continue
            ax.plot(cols["t_s"], cols[fig_spec["y"]], label=v, lw=1.2)
        for h in fig_spec.get("hlines", []):
            ax.axhline(h["y"], color=h.get("color", "k"), ls="--", lw=0.8, label=h.get("label"))
        ax.set_xlabel("simulated time [s]")
        ax.set_ylabel(fig_spec.get("ylabel", fig_spec["y"]))
        if "ylim" in fig_spec:  # e.g. delta/d^2 after a fall is -1e6: keep the scale readable
            ax.set_ylim(*fig_spec["ylim"])
        ax.set_title(fig_spec.get("title", ""), fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        png = os.path.join(out_dir, fig_spec["file"])
        fig.savefig(png)
        plt.close(fig)
        pngs.append(png)
    return pngs


def expand_checks(sc, suffixes):
    """The scenario's checks for every avatar: a check of variant V applies to each run
    V<suffix> (suffix '' for a scenario with one avatar)."""
    out = []
    for c in sc.get("checks", []):
        for suf in suffixes:
            e = dict(c, variant=c["variant"] + suf)
            if "of" in c:
                e["of"] = c["of"] + suf
            out.append(e)
    return out


def check(sc, results, suffixes=("",)):
    """Acceptance checks of the scenario; returns rows (what, value, criterion, ok)."""
    rows = []
    failed_reported = set()
    for c in expand_checks(sc, suffixes):
        v = results.get(c["variant"], {})
        if v.get("_failed"):
            if c["variant"] not in failed_reported:
                rows.append((f"{c['variant']}: run", v["_failed"], "runs to the end", False))
                failed_reported.add(c["variant"])
            continue
        val = v.get(c["key"])
        crit = c["criterion"]
        ok = False
        if val is not None:
            if crit.startswith(">=key:"):  # against another measure of the same run
                other = v.get(crit[6:])
                ok = other is not None and val >= other
                crit = f">= {crit[6:]} ({fmt(other)})"
            elif crit.startswith("<="):
                ok = val <= float(crit[2:])
            elif crit.startswith(">="):
                ok = val >= float(crit[2:])
            elif crit.startswith("<"):
                ok = val < float(crit[1:])
            elif crit.startswith(">"):
                ok = val > float(crit[1:])
            elif crit.startswith("=="):
                ok = val == float(crit[2:])
            elif crit in ("true", "false"):
                ok = bool(val) == (crit == "true")
            elif crit.startswith("ratio>="):
                other = results.get(c["of"], {}).get(c["key"])
                ok = other is not None and other > 0 and val / other >= float(crit[7:])
                crit = f"{c['variant']}/{c['of']} {crit[5:]}"
                val = (val / other) if other else val
        if c.get("goal"):  # an open issue's acceptance: printed, never the exit code
            crit = f"{crit} (goal)"
        rows.append((f"{c['variant']}: {c.get('label', c['key'])}", val, crit, ok))
    return rows


def fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def main():
    ap = argparse.ArgumentParser(prog="./vh demo", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="Scenarios: " + ", ".join(ALL))
    ap.add_argument("scenarios", nargs="*", help="scenarios to run (default: all)")
    ap.add_argument("--root", required=True, help=argparse.SUPPRESS)
    ap.add_argument("--bin", required=True, help=argparse.SUPPRESS)
    ap.add_argument("--out", default=None, help="output directory (default: <repo>/out)")
    ap.add_argument("--realtime", action="store_true", help="wall-clock pacing at 1 kHz instead of lockstep")
    ap.add_argument("--qos-set", default="local", help="QoS profile set: local, interop, multihost")
    ap.add_argument("--timeout", type=float, default=60.0, help="give up when no state arrives for this long [s]")
    sched = ap.add_mutually_exclusive_group()
    sched.add_argument("--pipelined", dest="schedule", action="store_const", const="pipelined",
                       help="pipelined lockstep" + (" (the default)" if DEFAULT_SCHEDULE == "pipelined" else "") +
                            ": step k applies the answer to state k-1, so physics and controller compute at the same time")
    sched.add_argument("--sequential", dest="schedule", action="store_const", const="sequential",
                       help="sequential lockstep" + (" (the default)" if DEFAULT_SCHEDULE == "sequential" else "") +
                            ": step k applies the answer to state k (no command delay)")
    ap.set_defaults(schedule=DEFAULT_SCHEDULE)
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="simulated seconds per run instead of each scenario's duration_s")
    ap.add_argument("--start-order", choices=["given", "reverse"], default="given",
                    help="order in which the services start (lockstep results do not depend on it)")
    ap.add_argument("--start-delay", type=float, default=0.0, metavar="S",
                    help="seconds between two service starts")
    ap.add_argument("--list", action="store_true", help="list the scenarios and exit")
    ap.add_argument("--variants", default="", help="comma-separated variants to run (default: all)")
    ap.add_argument("--avatars", default="", help="comma-separated avatar names of a scenario with several "
                                                  "avatars (default: all), e.g. s120,s175")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    ap.add_argument("--no-checks", action="store_true",
                    help="exit 0 when every run went to its end, whatever the acceptance numbers")
    ap.add_argument("--summary-name", default="summary.md", help="file name of the summary in --out")
    ap.add_argument("--assert", dest="asserts", action="append", default=[], metavar="TEXT",
                    help="only the checks whose 'variant: label' contains TEXT decide the exit code "
                         "(repeatable; the others are still evaluated and printed)")
    ap.add_argument("--no-snapshots", action="store_true", help="skip the pictures of the avatar (out/<scenario>/snapshots; --no-plots skips them too)")
    ap.add_argument("--view", action="store_true", help="run the live viewer during each run: http://127.0.0.1:8765/")
    args = ap.parse_args()
    args.root = os.path.abspath(args.root)  # config files name paths relative to themselves
    args.bin = os.path.abspath(args.bin)
    no_shots = args.no_snapshots or args.no_plots
    why = None if no_shots else snapshots.available(args.root, args.bin)
    args.snapshots_ok = not no_shots and why is None
    if why:
        log(f"no snapshots: {why}")
    all_snapshots = []
    if args.list:
        for n in ALL:
            print(n)
        return 0
    out_root = args.out or os.path.join(args.root, "out")
    names = args.scenarios or ALL
    shared = os.path.abspath(os.path.join(args.root, "..", "shared", "data"))
    all_rows = []
    timing_rows = []
    any_fail = False
    t_start = time.time()
    for i, name in enumerate(names):
        try:
            sc = load_scenario(args.root, name)
        except SetupError as e:
            log(f"error: {e}")
            return 2
        sc["name"] = name
        if args.duration is not None:
            if not args.duration > 0:
                log("error: --duration must be > 0")
                return 2
            sc["duration_s"] = args.duration
        out_dir = os.path.join(out_root, name)
        os.makedirs(out_dir, exist_ok=True)
        needs = sc.get("needs_shared_data")
        if needs and not os.path.isfile(os.path.join(shared, needs)):
            log(f"{name}: skipped, it needs ../shared/data/{needs} (not in a user's clone)")
            all_rows.append((name, "skipped", f"needs ../shared/data/{needs}", "", None))
            continue
        # One avatar (key avatar) or several (key avatars: each variant runs on each, as
        # <variant>_<avatar name>).
        many = "avatars" in sc
        avatars = sc["avatars"] if many else [sc["avatar"]]
        wanted_av = [a for a in args.avatars.split(",") if a]
        if many and wanted_av:
            avatars = [a for a in avatars if a["name"] in wanted_av]
        results = {}
        suffixes = []
        wanted = [v for v in args.variants.split(",") if v]
        base = int(os.environ.get("VH_DEMO_DOMAIN", "60"))  # another base: demos running side by side
        for ai, av in enumerate(avatars):
            suffix = f"_{av['name']}" if many else ""
            suffixes.append(suffix)
            urdf = os.path.join(out_dir, f"avatar{suffix}.urdf")
            cmd = [os.path.join(args.bin, "vh-manikin"), "--stature", str(av["stature_m"]), "--mass",
                   str(av["mass_kg"]), "--sex", av.get("sex", "m"), "-o", urdf]
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode != 0:
                log(f"error: {' '.join(cmd)} failed:\n{r.stderr}")
                return 2
            ctx = {"scenario_dir": sc["_dir"], "out_dir": out_dir, "urdf": urdf, "root": args.root,
                   "shared_data": shared, "mode": "realtime" if args.realtime else "lockstep",
                   "duration_s": sc["duration_s"], "role_map": "", "avatar": av.get("name", ""),
                   "stature_m": av["stature_m"], "mass_kg": av["mass_kg"]}
            ctx["clip"] = os.path.join(sc["_dir"], expand(sc.get("clip", "clip.bvh"), ctx))
            ctx["gateway"] = os.path.join(sc["_dir"], expand(sc.get("gateway", "gateway.yaml"), ctx))
            for j, variant in enumerate(sc["variants"]):
                if wanted and variant["name"] not in wanted:
                    continue
                run = dict(variant, name=variant["name"] + suffix)
                log(f"{name}/{run['name']}: starting ({'realtime' if args.realtime else args.schedule + ' lockstep'}"
                    f"{', avatar ' + str(av['stature_m']) + ' m' if many else ''})")
                try:
                    results[run["name"]] = run_variant(args, sc, run, base + (i * 7 + ai * 3 + j) % 150, ctx)
                except SetupError as e:
                    log(f"error: {e}")
                    return 2
                res = results[run["name"]]
                if res.get("_failed"):
                    log(f"{name}/{run['name']}: FAILED: {res['_failed']}")
        pngs = [] if args.no_plots else plot(sc, results, out_dir)
        if args.snapshots_ok:
            all_snapshots += [(name, p) for p in snapshots.take(args.root, args.bin, sc, results, out_dir, log)]
            pngs += [p for n, p in all_snapshots if n == name]
        for what, val, crit, ok in check(sc, results, suffixes):
            asserted = (not args.asserts or any(a in what for a in args.asserts)) and not str(crit).endswith("(goal)")
            if (not args.no_checks and asserted) or what.endswith(": run"):
                any_fail |= not ok
            all_rows.append((name, what, fmt(val), crit, ok))
        for v, res in results.items():
            for key, label in sc.get("report", {}).items():
                val = res
                for part in key.split("."):  # nested keys: locomotion.landing_error_m.p50
                    val = val.get(part) if isinstance(val, dict) else None
                if val is not None:
                    all_rows.append((name, f"{v}: {label}", fmt(val), "reported", None))
            if res.get("_failed") is None and args.realtime:
                # Realtime runs differ run to run and physics outlives the probe's window.
                timing_rows.append((name, f"{v}: state digest (realtime)", res.get("physics_digest")))
            elif res.get("_failed") is None:
                dval, dok = digest_row(res)
                all_rows.append((name, f"{v}: state digest", dval, "physics = probe", dok))
                any_fail |= not dok
                if not args.realtime:
                    # A lockstep wait that timed out makes the run depend on timing.
                    faults = lockstep_faults(res)
                    all_rows.append((name, f"{v}: lockstep waits timed out (physics / controller)",
                                     f"{faults[0]} / {faults[1]}", "0 / 0 (else not reproducible)",
                                     faults == (0, 0)))
                    any_fail |= faults != (0, 0)
                    off = states_off_schedule(res)
                    all_rows.append((name, f"{v}: states off the {args.schedule} schedule (controller)",
                                     str(off), "0 (physics and controller agree)", off == 0))
                    any_fail |= off != 0
            # Wall-clock rows: they differ between identical runs (the table below).
            if args.realtime:
                lat = res.get("latency_us", {})
                if lat.get("p50") is not None:
                    timing_rows.append((name, f"{v}: mocap-to-torque latency p50/p99 [us]",
                                        f"{lat['p50']:.0f} / {lat['p99']:.0f}"))
            else:
                lead = res.get("targets_lead_ms", {})
                if lead.get("p50") is not None:
                    timing_rows.append((name, f"{v}: gateway lead p50/max [ms of sim time]",
                                        f"{lead['p50']:.0f} / {lead['max']:.0f}"))
            ans = res.get("answer_us", {})
            if ans.get("p50") is not None:
                timing_rows.append((name, f"{v}: controller answer time p50/p99 [us]",
                                    f"{ans['p50']:.0f} / {ans['p99']:.0f}"))
            if "sim_per_wall" in res:
                timing_rows.append((name, f"{v}: speed [sim s / wall s]", fmt(res["sim_per_wall"])))
            for svc, info in sorted(res.get("services", {}).items()):
                cnt = info.get("counters", {})
                misses = sum(val for k, val in cnt.items() if "deadline" in k)
                # physics' loop overruns; the controller's states skipped (it has no loop of its own)
                overruns = sum(val for k, val in cnt.items() if "overrun" in k or k == "states_skipped")
                timing_rows.append((name, f"{v}: {svc} deadline misses / overruns", f"{misses} / {overruns}"))
        # The ergonomic probe samples the state stream as it arrives, outside physics' start
        # barrier: its numbers are not (yet) reproducible bit for bit, so they stand with the
        # wall-clock rows; they are reported, never checked.
        for what, val, crit, ok in ergo_report.report(sc, results, out_dir, plots=not args.no_plots):
            timing_rows.append((name, f"{what} (ergonomics)", val))
        for p in pngs:
            log(f"wrote {os.path.relpath(p, args.root)}")
    mode = "realtime" if args.realtime else f"lockstep ({args.schedule})"
    lines = ["# vh demo summary", "",
             f"mode: {mode}, QoS set: {args.qos_set}", "",
             "| scenario | measure | value | criterion | result |", "|---|---|---|---|---|"]
    for name, what, val, crit, ok in all_rows:
        res = "" if ok is None else ("pass" if ok else "**FAIL**")
        lines.append(f"| {name} | {what} | {val} | {crit} | {res} |")
    # In lockstep the table above is the same for the same inputs, bit for bit; this one
    # is measured on the wall clock and differs from run to run.
    lines += ["", f"Wall clock (differs between runs; total {time.time() - t_start:.1f} s):", "",
              "| scenario | measure | value |", "|---|---|---|"]
    for name, what, val in timing_rows:
        lines.append(f"| {name} | {what} | {val} |")
    if all_snapshots:
        lines += ["", "## Snapshots (the viewer's page, headless Chromium)", ""]
        lines += [f"![{n}: {os.path.basename(p)}]({os.path.relpath(p, out_root)})" for n, p in all_snapshots]
    text = "\n".join(lines) + "\n"
    os.makedirs(out_root, exist_ok=True)
    with open(os.path.join(out_root, args.summary_name), "w") as f:
        f.write(text)
    print(text)
    log(f"summary written to {os.path.relpath(os.path.join(out_root, args.summary_name), args.root)}")
    return 1 if any_fail else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(130)
