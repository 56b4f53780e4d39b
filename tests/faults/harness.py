"""The running system of the fault tests and the soak run (tests/faults/README.md).

System starts the dwarf_balance scenario's services (physics, controller, mocap gateway
with the clip looped) in realtime, each as its own process over real Fast DDS, and one
vh-fault-watch observer whose lines it parses in a thread. Faults are plain signals to
the services' own PIDs (SIGKILL, SIGSTOP/SIGCONT); a killed service is started again
with the same command line. MachineProbe runs vh-machine-probe beside them (the soak).
"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))


class Failure(Exception):
    pass


class Skip(Exception):
    pass


# The physics health counters kept in Watch.physics_series.
SERIES_COUNTERS = ("steps", "command.deadline_missed", "loop.late_wakes", "loop.long_iterations")


class Watch:
    """The observer's lines, parsed: ticks, safe-hold events and health samples."""

    def __init__(self, cmd, env):
        self.t0 = time.monotonic()
        self.p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, text=True)
        self.lock = threading.Lock()
        self.ticks = []      # (t, dict)
        self.safe_on = []    # (t, step, steps_since_command)
        self.safe_off = []   # (t, step)
        self.health = {}     # service -> (t, state, {counter: value})
        self.health_log = []  # (t, service, {counter: value}), every health line
        # (t, {counter: value}) of every physics health line, never trimmed: the soak times
        # the command deadline misses against the machine probe with it
        self.physics_series = []
        self.lines = []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def now(self):
        return time.monotonic()  # the watcher's clock (CLOCK_MONOTONIC)

    def _read(self):
        for line in self.p.stdout:
            line = line.rstrip("\n")
            f = line.split()
            with self.lock:
                self.lines.append(line)
                if len(self.lines) > 2000:
                    del self.lines[:1000]
                try:
                    if f and f[0] == "tick":
                        d = {f[i]: float(f[i + 1]) for i in range(2, len(f) - 1, 2)}
                        self.ticks.append((float(f[1]), d))
                    elif f and f[0] == "safe_on":
                        self.safe_on.append((float(f[1]), int(f[3]), int(f[5])))
                    elif f and f[0] == "safe_off":
                        self.safe_off.append((float(f[1]), int(f[3])))
                    elif f and f[0] == "health" and len(f) >= 4:
                        counters = dict(kv.split("=", 1) for kv in f[4:] if "=" in kv)
                        self.health[f[2]] = (float(f[1]), f[3], {k: int(v) for k, v in counters.items()})
                        self.health_log.append((float(f[1]), f[2], self.health[f[2]][2]))
                        if f[2] == "physics":
                            c = self.health[f[2]][2]
                            self.physics_series.append((float(f[1]), {k: c[k] for k in SERIES_COUNTERS if k in c}))
                        if len(self.health_log) > 4000:
                            del self.health_log[:2000]
                except (ValueError, IndexError):
                    pass

    def last(self):
        with self.lock:
            return self.ticks[-1][1] if self.ticks else {}

    def rate(self, key, window_s=0.5):
        """How much `key` grew over the last window_s of ticks, per second."""
        with self.lock:
            if len(self.ticks) < 2:
                return 0.0
            t_end, d_end = self.ticks[-1]
            for t, d in reversed(self.ticks):
                if t_end - t >= window_s:
                    return (d_end.get(key, 0) - d.get(key, 0)) / (t_end - t)
            t, d = self.ticks[0]
            return (d_end.get(key, 0) - d.get(key, 0)) / max(t_end - t, 1e-3)

    def counter_range(self, service, name, since):
        """(min, max) of a service's health counter over the health lines after `since`."""
        with self.lock:
            v = [c[name] for t, svc, c in self.health_log if svc == service and t > since and name in c]
        return (min(v), max(v)) if v else (None, None)

    def tick_range(self, key, since):
        """(min, max) of a tick field over the ticks after `since`."""
        with self.lock:
            v = [d[key] for t, d in self.ticks if t > since and key in d]
        return (min(v), max(v)) if v else (None, None)

    def max_gap_ms(self, since):
        """The longest gap between two physics states in the ticks after `since`."""
        with self.lock:
            return max([d.get("gap_ms", 0.0) for t, d in self.ticks if t > since] or [0.0])

    def wait(self, cond, timeout_s, what):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if cond():
                return
            if self.p.poll() is not None:
                raise Failure(f"the watcher exited ({self.p.returncode}): {self.tail()}")
            time.sleep(0.05)
        raise Failure(f"{what}: not within {timeout_s:.1f} s (last tick {self.last()})")

    def tail(self, n=8):
        with self.lock:
            return "\n  ".join(self.lines[-n:])

    def stop(self):
        interrupt(self.p)


def interrupt(p, grace_s=5.0):
    """SIGINT to a process we started; SIGKILL after grace_s."""
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def security_init(root, folder):
    """Fresh DDS-Security material in `folder` (./vh security init); returns the folder."""
    subprocess.run([sys.executable, os.path.join(root, "deploy", "security", "vh_security.py"), "init",
                    "--dir", folder, "--days", "2"], check=True, capture_output=True)
    return folder


def write_peer_profiles(src_dir, dst_dir, addresses, sets=("interop", "secure-udp")):
    """Copies of the UDP sets' profiles whose initialPeersList is the loopback plus
    `addresses` (the hosts of a deployment without a discovery server)."""
    os.makedirs(dst_dir, exist_ok=True)
    peers = "".join(f"<locator><udpv4><address>{ip}</address></udpv4></locator>"
                    for ip in ["127.0.0.1"] + list(addresses))
    for name in sets:
        with open(os.path.join(src_dir, f"{name}.xml")) as f:
            xml = f.read()
        xml, n = re.subn(r"<initialPeersList>.*?</initialPeersList>", f"<initialPeersList>{peers}</initialPeersList>",
                         xml, flags=re.S)
        if n != 1:
            raise Failure(f"{src_dir}/{name}.xml: expected one initialPeersList, found {n}")
        with open(os.path.join(dst_dir, f"{name}.xml"), "w") as f:
            f.write(xml)


class System:
    SERVICES = ("physics", "controller", "mocap_gateway")

    def __init__(self, root, bindir, qos_set="local", domain=None, scenario="dwarf_balance",
                 log_dir=None, extra_env=None, live_mvn_port=0, netns=False, realtime=False):
        self.root, self.bin, self.qos_set = root, bindir, qos_set
        self.realtime = realtime  # physics' and the controller's loops with --realtime (SCHED_FIFO)
        self.domain = domain if domain is not None else 100 + os.getpid() % 100
        self.tmp = tempfile.mkdtemp(prefix="vh_faults_")
        self.log_dir = log_dir or self.tmp
        self.env = dict(os.environ, VH_DOMAIN_ID=str(self.domain), VH_QOS_SET=qos_set)
        self.env.update(extra_env or {})
        if qos_set.startswith("secure") and "VH_SECURITY_DIR" not in (extra_env or {}):
            # fresh DDS-Security material for this run (./vh security init)
            self.env["VH_SECURITY_DIR"] = security_init(root, os.path.join(self.tmp, "security"))
        self.procs = {}
        self.cmds = {}
        self.logs = {}
        self.watch = None
        self.services = list(self.SERVICES)
        self.ns = None
        self.discovery = None
        self._configure(scenario, live_mvn_port)
        if netns:
            self._make_hosts()

    # Two "hosts": network namespaces A (physics, gateway, the watcher) and B (the
    # controller) joined by a veth pair. secure-udp discovers through initial peers (Fast
    # DDS 2.9's discovery server has no security): copies of the UDP sets' profiles whose
    # initialPeersList holds both hosts' addresses (as deploy/qos/secure-udp.xml says), in
    # VH_QOS_DIR; every other set is replaced by multihost, with a discovery server in A.
    def _make_hosts(self):
        tag = str(os.getpid() % 100000)
        a, b, va, vb = f"vhf{tag}a", f"vhf{tag}b", f"vhf{tag}va", f"vhf{tag}vb"
        net = 1 + os.getpid() % 250
        ip_a, ip_b = f"10.232.{net}.1", f"10.232.{net}.2"
        self.ns = {"a": a, "b": b, "vb": vb}
        self.ip = {"a": ip_a, "b": ip_b}
        for cmd in (f"ip netns add {a}", f"ip netns add {b}", f"ip link add {va} type veth peer name {vb}",
                    f"ip link set {va} netns {a}", f"ip link set {vb} netns {b}",
                    f"ip -n {a} addr add {ip_a}/24 dev {va}", f"ip -n {b} addr add {ip_b}/24 dev {vb}",
                    f"ip -n {a} link set lo up", f"ip -n {b} link set lo up", f"ip -n {a} link set {va} up",
                    f"ip -n {b} link set {vb} up"):
            r = subprocess.run(cmd.split(), capture_output=True, text=True)
            if r.returncode != 0:
                self.cleanup()
                raise Skip(f"network namespaces: '{cmd}' failed here: {r.stderr.strip()}")
        if self.qos_set == "secure-udp":
            qos_dir = os.path.join(self.tmp, "qos")
            write_peer_profiles(os.path.join(self.root, "deploy", "qos"), qos_dir, [ip_a, ip_b])
            self.env["VH_QOS_DIR"] = qos_dir
            self.discovery_cmd = None
            return
        if self.qos_set == "secure":
            self.cleanup()
            raise Failure("QoS set secure is shared memory: across network namespaces use secure-udp")
        # any other set: multihost (faults.py's link case passes its default, interop)
        self.qos_set = "multihost"
        self.env["VH_QOS_SET"] = "multihost"
        self.env["VH_DISCOVERY_SERVER"] = f"{ip_a}:11811"
        self.discovery_cmd = ["ip", "netns", "exec", a, "/usr/bin/fastdds", "discovery", "-i", "0", "-l", ip_a,
                              "-p", "11811"]

    def host_of(self, name):
        if not self.ns:
            return []
        return ["ip", "netns", "exec", self.ns["b" if name == "controller" else "a"]]

    def link(self, up):
        """Takes the controller's host link down or up."""
        subprocess.run(["ip", "-n", self.ns["b"], "link", "set", self.ns["vb"], "up" if up else "down"], check=True)

    def _configure(self, scenario, live_mvn_port):
        sys.path.insert(0, os.path.join(self.root, "deploy", "demo"))
        import demo  # the demo runner's scenario loading and config expansion
        sc = demo.load_scenario(self.root, scenario)
        av = sc["avatar"]
        urdf = os.path.join(self.tmp, "avatar.urdf")
        subprocess.run([os.path.join(self.bin, "vh-manikin"), "--stature", str(av["stature_m"]), "--mass",
                        str(av["mass_kg"]), "--sex", av.get("sex", "m"), "-o", urdf], check=True,
                       capture_output=True)
        ctx = {"scenario_dir": sc["_dir"], "out_dir": self.tmp, "urdf": urdf, "root": self.root,
               "shared_data": "", "mode": "realtime", "duration_s": sc["duration_s"], "role_map": ""}
        ctx["clip"] = os.path.join(sc["_dir"], demo.expand(sc.get("clip", "clip.bvh"), ctx))
        ctx["gateway"] = os.path.join(sc["_dir"], demo.expand(sc.get("gateway", "gateway.yaml"), ctx))
        variant = sc["variants"][0]
        vctx = dict(ctx, variant=variant["name"], variant_dir=self.tmp)
        demo.write_configs(sc, variant, vctx)
        for svc in sc["services"]:
            svc = demo.expand(svc, vctx)
            cmd = [os.path.join(self.bin, svc["bin"])] + [str(a) for a in svc.get("args", [])]
            cmd += svc.get("mode_flag_realtime", [])
            if self.realtime and svc["name"] in ("physics", "controller"):
                cmd.append("--realtime")
            if svc["name"] == "mocap_gateway":
                cmd.append("--loop")
                if live_mvn_port:
                    # the live Xsens MVN stream instead of the file, sent by vh-mocap-send
                    i = cmd.index("--file")
                    clip = cmd[i + 1]
                    cmd[i:i + 2] = ["--live-mvn", str(live_mvn_port), "--mvn-bind", "127.0.0.1"]
                    cmd.remove("--loop")
                    # the gateway reads MVN segment names (mocap_gateway/config/mvn_live.yaml);
                    # the sender maps the clip's joints onto them
                    cmd[cmd.index("--config") + 1] = os.path.join(self.root, "mocap_gateway", "config",
                                                                  "mvn_live.yaml")
                    import yaml
                    with open(ctx["gateway"]) as f:
                        send_cfg = yaml.safe_load(f)
                    send_cfg["mvn_segments"] = {
                        "Pelvis": "Hips", "L3": "Spine", "T8": "Chest", "Neck": "Neck", "Head": "Head",
                        "RightShoulder": "RightShoulder", "RightUpperArm": "RightArm",
                        "RightForeArm": "RightForeArm", "RightHand": "RightHand",
                        "LeftShoulder": "LeftShoulder", "LeftUpperArm": "LeftArm",
                        "LeftForeArm": "LeftForeArm", "LeftHand": "LeftHand",
                        "RightUpperLeg": "RightUpLeg", "RightLowerLeg": "RightLeg", "RightFoot": "RightFoot",
                        "RightToe": "RightToeBase", "LeftUpperLeg": "LeftUpLeg", "LeftLowerLeg": "LeftLeg",
                        "LeftFoot": "LeftFoot", "LeftToe": "LeftToeBase"}
                    send_path = os.path.join(self.tmp, "mvn_send.yaml")
                    with open(send_path, "w") as f:
                        yaml.safe_dump(send_cfg, f)
                    self.cmds["mvn_sender"] = [os.path.join(self.bin, "vh-mocap-send"), clip, "--port",
                                               str(live_mvn_port), "--host", "127.0.0.1", "--loop",
                                               "--config", send_path]
                    self.services.append("mvn_sender")
            self.cmds[svc["name"]] = cmd

    def start(self, name):
        log = open(os.path.join(self.log_dir, f"{name}.log"), "a")
        log.write(f"--- {time.strftime('%H:%M:%S')} $ {' '.join(self.cmds[name])}\n")
        log.flush()
        self.logs[name] = log
        # `ip netns exec` execs the service itself: the PID is the service's
        self.procs[name] = subprocess.Popen(self.host_of(name) + self.cmds[name], stdout=log, stderr=subprocess.STDOUT, env=self.env,
                                            cwd=self.root)

    def start_all(self, watch_seconds, latency_skip_s=0.0, health_every_s=None):
        if self.ns and self.discovery_cmd:
            self.discovery = subprocess.Popen(self.discovery_cmd, stdout=subprocess.DEVNULL,
                                              stderr=subprocess.DEVNULL, start_new_session=True)
            time.sleep(1.0)
            if self.discovery.poll() is not None:
                raise Failure("fastdds discovery did not start")
        self.watch = Watch(self.host_of("watch") + [os.path.join(self.bin, "vh-fault-watch"), "--seconds",
                                                    str(watch_seconds), "--latency-skip", str(latency_skip_s)]
                           + (["--health-every", str(health_every_s)] if health_every_s is not None else []),
                           self.env)
        for n in self.services:
            self.start(n)
        # Up when commands answer states and physics is out of its initial hold.
        self.watch.wait(lambda: self.watch.rate("commands") > 200 and self.watch.last().get("safe") == 0,
                        60, "the system did not come up (commands flowing, physics not in safe hold)")

    def pid(self, name):
        return self.procs[name].pid

    def alive(self, name):
        return self.procs[name].poll() is None

    def signal(self, name, sig):
        os.kill(self.procs[name].pid, sig)

    def kill(self, name):
        self.signal(name, signal.SIGKILL)
        self.procs[name].wait(timeout=10)

    def check_alive(self, names=None):
        for n in names or self.services:
            if not self.alive(n):
                raise Failure(f"{n} exited with {self.procs[n].returncode} (see {self.log_dir}/{n}.log)")

    def rss_kb(self, name):
        try:
            with open(f"/proc/{self.procs[name].pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        return int(line.split()[1])
        except OSError:
            pass
        return -1

    def thread_cpu_s(self, name):
        """CPU seconds (user + system) per thread of a service (or "watch"): {"main": s,
        "<comm>:<tid>": s, ...} (Fast DDS 2.9 does not name its threads: they carry the
        process's name); {} when the process is gone."""
        p = self.watch.p if name == "watch" else self.procs.get(name)
        out = {}
        if p is None:
            return out
        hz = os.sysconf("SC_CLK_TCK")
        try:
            tids = os.listdir(f"/proc/{p.pid}/task")
        except OSError:
            return out
        for tid in tids:
            try:
                with open(f"/proc/{p.pid}/task/{tid}/stat") as f:
                    stat = f.read()
            except OSError:
                continue
            comm = stat[stat.index("(") + 1:stat.rindex(")")]
            rest = stat[stat.rindex(")") + 2:].split()
            key = "main" if tid == str(p.pid) else f"{comm}:{tid}"
            out[key] = (int(rest[11]) + int(rest[12])) / hz  # utime, stime
        return out

    def report_failure(self, what, log=print):
        """Prints a failure with the watcher's last lines and each service's log tail."""
        log(f"{what}\n  watcher: {self.watch.tail() if self.watch else ''}")
        for n in self.services:
            try:
                with open(os.path.join(self.log_dir, f"{n}.log")) as f:
                    log(f"  --- {n}.log (tail)\n" + "".join(f.readlines()[-15:]))
            except OSError:
                pass

    def stop(self):
        for p in self.procs.values():
            if p.poll() is None:
                try:
                    p.send_signal(signal.SIGCONT)
                    p.send_signal(signal.SIGINT)
                except ProcessLookupError:
                    pass
        end = time.monotonic() + 8
        for n, p in self.procs.items():
            try:
                p.wait(timeout=max(0.1, end - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
                raise Failure(f"{n} did not stop within 8 s of SIGINT (hangs)")
        if self.watch:
            self.watch.stop()
        if self.discovery:
            interrupt(self.discovery)
        for log in self.logs.values():
            log.close()

    def remove_hosts(self):
        if self.ns:
            for n in ("a", "b"):
                subprocess.run(["ip", "netns", "del", self.ns[n]], capture_output=True)
            self.ns = None

    def cleanup(self):
        self.remove_hosts()
        shutil.rmtree(self.tmp, ignore_errors=True)



class MachineProbe:
    """vh-machine-probe beside the services (tests/faults/README.md, "Soak"): its 1 Hz
    cumulative lines, parsed in a thread, and its JSON once it has stopped. t_launch and
    t_exit are this process's CLOCK_MONOTONIC around its life, an independent measure of
    its duration."""

    def __init__(self, bindir, out_dir, seconds, realtime, priority=None, record_us=500):
        self.json_path = os.path.join(out_dir, "machine_probe.json")
        cmd = [os.path.join(bindir, "vh-machine-probe"), "--seconds", str(seconds), "--json", self.json_path,
               "--record-us", str(int(record_us))]
        if realtime:
            cmd.append("--realtime")
        if priority is not None:
            cmd += ["--priority", str(priority)]
        self.cmd = cmd
        self.lock = threading.Lock()
        self.samples = []  # (t, {field: value}), cumulative
        self.lines = []
        self.t_launch = time.monotonic()
        self.p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.t_exit = None
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in self.p.stdout:
            f = line.split()
            with self.lock:
                self.lines.append(line.rstrip("\n"))
                del self.lines[:-20]
                if f and f[0] == "probe":
                    try:
                        self.samples.append((float(f[1]), {f[i]: int(f[i + 1]) for i in range(2, len(f) - 1, 2)}))
                    except (ValueError, IndexError):
                        pass

    def last(self):
        with self.lock:
            return dict(self.samples[-1][1]) if self.samples else {}

    def alive(self):
        return self.p.poll() is None

    def stop(self):
        """SIGINT, wait for its JSON; returns it (None when the probe failed)."""
        self.t_stop = time.monotonic()
        interrupt(self.p, grace_s=10.0)
        self.t_exit = time.monotonic()
        self.thread.join(timeout=5)
        try:
            with open(self.json_path) as f:
                return json.load(f)
        except (OSError, ValueError):
            return None

    def tail(self):
        with self.lock:
            return "\n  ".join(self.lines[-5:])
