#!/usr/bin/env python3
"""stalls.py against hand-computed cases: intervals, coincidence, chance, log parsing."""
import os
import sys
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import stalls  # noqa: E402


class Intervals(unittest.TestCase):
    def test_a_stall_is_the_span_from_its_boundary_to_its_late_wake(self):
        # woke at 10.0 s, 2000 us late: stalled over [9.998, 10.0]; the 400 us one is below 500
        iv = stalls.stall_intervals([[10.0, 2000.0, 0], [11.0, 400.0, 0]], 500)
        self.assertEqual(len(iv), 1)
        self.assertAlmostEqual(iv[0][0], 9.998)
        self.assertAlmostEqual(iv[0][1], 10.0)

    def test_every_cpu_is_when_all_cpus_were_stalled_at_once(self):
        st = [[10.0, 2000.0, 0], [10.001, 2000.0, 1],  # overlap [9.999, 10.0]
              [20.0, 1000.0, 0]]                      # cpu 0 only
        iv = stalls.every_cpu_intervals(st, 500, [0, 1])
        self.assertEqual(len(iv), 1)
        self.assertAlmostEqual(iv[0][0], 9.999)
        self.assertAlmostEqual(iv[0][1], 10.0)

    def test_overlap_within_the_window_either_side(self):
        m = [(10.0, 10.002)]
        self.assertTrue(stalls.overlaps(m, 10.006, 10.006, 0.005))   # 4 ms after its end
        self.assertFalse(stalls.overlaps(m, 10.008, 10.009, 0.005))  # 6 ms after
        self.assertTrue(stalls.overlaps(m, 9.990, 9.996, 0.005))     # ends 4 ms before it starts
        self.assertFalse(stalls.overlaps(m, 9.990, 9.994, 0.005))
        self.assertFalse(stalls.overlaps([], 1.0, 2.0, 0.005))

    def test_coverage_of_widened_stalls(self):
        # two 2 ms stalls widened by 4 ms each side: 10 ms each, of a 1 s run
        m = [(1.0, 1.002), (1.5, 1.502)]
        self.assertAlmostEqual(stalls.coverage(m, 0.004, 0.004, 0.0, 1.0 + 1.0), 0.02 / 2.0)
        # widened into each other: one interval
        self.assertAlmostEqual(stalls.coverage([(1.0, 1.002), (1.006, 1.008)], 0.004, 0.004, 0.0, 10.0),
                               (1.012 - 0.996) / 10.0)


class Correlate(unittest.TestCase):
    def test_counts_during_and_quiet_and_what_chance_gives(self):
        m = [(5.0, 5.010)]
        events = [(5.002, 5.004, 1), (5.012, 5.013, 3), (7.0, 7.001, 2), (50.0, 50.001, 9)]  # last outside
        c = stalls.correlate(events, m, 0.005, 0.0, 10.0)
        self.assertEqual(c["n"], 6)
        self.assertEqual(c["during_stall"], 4)
        self.assertEqual(c["quiet"], 2)
        # mean event length 4/3 ms: the stall widened to [5.0 - 5 - 1.333 ms, 5.010 + 5 ms]
        share = (0.010 + 0.005 + 0.005 + 0.004 / 3) / 10.0
        self.assertAlmostEqual(c["stall_time_share"], round(share, 5))
        self.assertAlmostEqual(c["expected_during_stall_by_chance"], round(6 * share, 1))
        self.assertAlmostEqual(c["quiet_longest_ms"], 1.0)  # (7.0, 7.001)


class Parsing(unittest.TestCase):
    def test_loop_events_and_lost_from_the_log(self):
        lines = ["[2026-12-25 10:00:00.000] [info] physics: loop_events late@100.500000:1500 long@100.600000:700\n",
                 "[..] [info] controller: loop_events late@1.0:1\n",
                 "[..] [warning] physics: loop_events_lost 7\n"]
        ev, lost = stalls.parse_loop_events(lines)
        self.assertEqual(lost, 7)
        self.assertEqual(len(ev["late"]), 1)
        self.assertAlmostEqual(ev["late"][0][0], 100.4985)
        self.assertAlmostEqual(ev["long"][0][1], 100.6)

    def test_health_buckets_are_the_increments_between_samples(self):
        series = [(1.0, {"m": 0}), (1.1, {"m": 0}), (1.2, {"m": 3}), (1.3, {"m": 4})]
        self.assertEqual(stalls.health_buckets(series, "m"), [(1.1, 1.2, 3), (1.2, 1.3, 1)])


if __name__ == "__main__":
    unittest.main()
