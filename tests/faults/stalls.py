"""Machine stalls against the services' late events (tests/faults/README.md, "Soak").

Pure functions over CLOCK_MONOTONIC seconds: the stalls of vh-machine-probe (its JSON's
"stalls": [t_wake_s, late_us, cpu]) as intervals [t_wake - late, t_wake], the services'
events as intervals too (a late wake-up: [wake - late, wake]; a long iteration: [end -
length, end]; the command deadline misses of one health interval: that interval), and an
event "coincides" with a stall when the two intervals, the stall's widened by a window on
each side, overlap. What chance alone would give is the same test for events placed at
random: the share of the time the widened stalls (also widened by the events' mean length)
cover.
"""
import re


def merge(intervals):
    """Sorted, overlapping or touching intervals joined: [(a, b), ...]."""
    out = []
    for a, b in sorted(intervals):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def stall_intervals(stalls, min_late_us, cpu=None):
    """[(start, end)] of the probe's stalls at least min_late_us late (of one CPU, or all)."""
    return merge([(t - late_us * 1e-6, t) for t, late_us, c in stalls
                  if late_us >= min_late_us and (cpu is None or c == cpu)])


def intersect(x, y):
    """The times in both merged interval lists."""
    out, i, j = [], 0, 0
    while i < len(x) and j < len(y):
        a, b = max(x[i][0], y[j][0]), min(x[i][1], y[j][1])
        if a < b:
            out.append((a, b))
        if x[i][1] < y[j][1]:
            i += 1
        else:
            j += 1
    return out


def every_cpu_intervals(stalls, min_late_us, cpus):
    """When the probe thread of every CPU in cpus was stalled at once (the whole machine)."""
    cpus = list(cpus)
    if not cpus:
        return []
    out = stall_intervals(stalls, min_late_us, cpus[0])
    for c in cpus[1:]:
        out = intersect(out, stall_intervals(stalls, min_late_us, c))
    return out


def overlaps(merged, a, b, window_s):
    """Whether [a, b] meets an interval of merged (disjoint, sorted) widened by window_s on
    each side."""
    # the ends of disjoint sorted intervals are sorted too: the first ending late enough
    lo, hi = 0, len(merged)
    while lo < hi:
        mid = (lo + hi) // 2
        if merged[mid][1] < a - window_s:
            lo = mid + 1
        else:
            hi = mid
    return lo < len(merged) and merged[lo][0] - window_s <= b


def coverage(merged, before_s, after_s, t0, t1):
    """Share of [t0, t1] within [start - before_s, end + after_s] of an interval of merged."""
    if t1 <= t0:
        return 0.0
    widened = merge([(max(t0, a - before_s), min(t1, b + after_s)) for a, b in merged])
    return sum(max(0.0, b - a) for a, b in widened) / (t1 - t0)


def correlate(events, merged, window_s, t0, t1):
    """events: [(start, end, count)] inside [t0, t1]. Returns the counts during a stall and
    with the machine quiet, the events (not counts) that chance alone would put during one,
    the share of [t0, t1] the widened stalls cover, and the longest quiet event [ms]."""
    events = [e for e in events if t0 <= e[1] <= t1]
    n = sum(c for _, _, c in events)
    during = sum(c for a, b, c in events if overlaps(merged, a, b, window_s))
    mean_len = sum(b - a for a, b, _ in events) / len(events) if events else 0.0
    cov = coverage(merged, window_s + mean_len, window_s, t0, t1)
    quiet_len = [b - a for a, b, _ in events if not overlaps(merged, a, b, window_s)]
    return {"n": n, "during_stall": during, "quiet": n - during,
            "expected_during_stall_by_chance": round(n * cov, 1), "stall_time_share": round(cov, 5),
            "quiet_longest_ms": round(1e3 * max(quiet_len, default=0.0), 3)}


LOOP_EVENT = re.compile(r"(late|long)@([0-9.]+):([0-9]+)")


def parse_loop_events(lines, service="physics"):
    """The loop events a service's LoopEventLog printed (bus/include/vh/bus/rate_loop.h):
    ({"late": [(start, end)], "long": [(start, end)]}, lost)."""
    out, lost = {"late": [], "long": []}, 0
    tag, lost_tag = f"{service}: loop_events ", f"{service}: loop_events_lost "
    for line in lines:
        if tag in line:
            for kind, t, us in LOOP_EVENT.findall(line[line.index(tag):]):
                end = float(t)
                out[kind].append((end - int(us) * 1e-6, end))
        elif lost_tag in line:
            lost += int(line.split(lost_tag, 1)[1].split()[0])
    return out, lost


def health_buckets(series, counter):
    """[(t_prev, t, delta)] of a counter between consecutive health samples, delta > 0."""
    out = []
    for (ta, ca), (tb, cb) in zip(series, series[1:]):
        d = cb.get(counter, 0) - ca.get(counter, 0)
        if d > 0:
            out.append((ta, tb, d))
    return out
