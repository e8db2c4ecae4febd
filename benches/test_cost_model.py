"""Tests of benches/cost_model.py on a synthetic criterion tree:
`python3 -m unittest discover -s benches -p 'test_*.py'` (as in .ci/run)."""

import json
import math
import pathlib
import tempfile
import unittest

import cost_model


def write_bench(root: pathlib.Path, full_id: str, median_ns: float) -> None:
    # Criterion's layout: <group>/<function>/<value>/new/{benchmark,estimates}.json.
    new = root.joinpath(*full_id.replace("+", "_").split("/"), "new")
    new.mkdir(parents=True)
    (new / "benchmark.json").write_text(json.dumps({"full_id": full_id}))
    (new / "estimates.json").write_text(
        json.dumps({"mean": {"point_estimate": 2 * median_ns}, "median": {"point_estimate": median_ns}})
    )


class CostModelTest(unittest.TestCase):
    def setUp(self) -> None:
        self.tmp = tempfile.TemporaryDirectory()
        self.root = pathlib.Path(self.tmp.name)
        self.counters = []
        # dp over K: time ∝ K², the cost model ∝ K, counted ∝ K^1.5.
        for k in [2, 4, 8]:
            write_bench(self.root / "criterion", f"scaling_dp/K/{k}", 1e6 * k * k)
            self.counters.append(
                {"group": "scaling_dp", "factor": "K", "value": k, "work": 10.0 * k,
                 "counted": k**1.5}
            )
        for t in [1, 2]:
            write_bench(self.root / "criterion", f"scaling_dp/threads/{t}", 4e6 / t)
            self.counters.append(
                {"group": "scaling_dp", "factor": "threads", "value": t, "work": 5.0, "counted": 3.0}
            )
        write_bench(self.root / "criterion", "exp_throughput/scalar", 4096 * 4.0)
        write_bench(self.root / "criterion", "exp_throughput/Avx2", 4096 * 1.0)
        self.counters.append({"group": "exp_throughput", "exps": 4096, "widest": "Avx2"})
        write_bench(self.root / "criterion", "belief_scaling/features/30", 750 * 2.0)
        self.counters.append({"group": "belief_scaling", "model": "features", "phi": 30, "exps": 750})
        write_bench(self.root / "criterion", "belief_scaling/features/900", 22500 * 0.5)
        self.counters.append(
            {"group": "belief_scaling", "model": "features", "phi": 900, "exps": 22500}
        )

    def tearDown(self) -> None:
        self.tmp.cleanup()

    def test_medians_are_read_by_full_id_from_the_median_not_the_mean(self) -> None:
        m = cost_model.read_medians(self.root / "criterion")
        self.assertEqual(m["scaling_dp/K/4"], 16e6)
        self.assertEqual(m["exp_throughput/Avx2"], 4096.0)

    def test_slope_is_the_least_squares_exponent(self) -> None:
        self.assertAlmostEqual(cost_model.slope([1, 2, 4], [3, 12, 48]), 2.0)
        # Noisy points: the fit, not the end points.
        xs = [1, 2, 4, 8]
        ys = [1.0, 2.2, 3.8, 8.4]
        lx, ly = [math.log(x) for x in xs], [math.log(y) for y in ys]
        mx, my = sum(lx) / 4, sum(ly) / 4
        expected = sum((a - mx) * (b - my) for a, b in zip(lx, ly)) / sum((a - mx) ** 2 for a in lx)
        self.assertAlmostEqual(cost_model.slope(xs, ys), expected)

    def test_sweeps_give_measured_predicted_and_counted_exponents(self) -> None:
        m = cost_model.read_medians(self.root / "criterion")
        (k, threads) = sorted(cost_model.sweeps(self.counters, m), key=lambda s: s.factor)
        self.assertEqual(k.values, [2, 4, 8])
        self.assertEqual(k.ms, [4.0, 16.0, 64.0])
        self.assertAlmostEqual(k.measured(), 2.0)
        self.assertAlmostEqual(k.predicted(), 1.0)
        self.assertAlmostEqual(k.counted_slope(), 1.5)
        self.assertAlmostEqual(threads.measured(), -1.0)
        self.assertEqual(threads.predicted(), -1.0)

    def test_a_missing_median_fails_naming_it(self) -> None:
        counters = self.counters + [
            {"group": "scaling_dp", "factor": "K", "value": 16, "work": 1.0, "counted": 1.0}
        ]
        with self.assertRaisesRegex(SystemExit, "scaling_dp/K/16"):
            cost_model.sweeps(counters, cost_model.read_medians(self.root / "criterion"))

    def test_belief_rates_are_exps_per_second_against_the_exp_kernels(self) -> None:
        m = cost_model.read_medians(self.root / "criterion")
        rates, widest = cost_model.exp_rates(self.counters, m)
        self.assertEqual(widest, "Avx2")
        self.assertAlmostEqual(rates["scalar"], 0.25e9)
        self.assertAlmostEqual(rates["Avx2"], 1e9)
        table = cost_model.belief_table(self.counters, m, rates, widest)
        # 750 exps in 1.5 µs: 0.5·10⁹/s, 2× scalar, half the AVX2 rate; 900: 2·10⁹/s.
        self.assertIn("| `features` | 30 | 750 | 1.50 | 0.500 | 2.00 | **0.50** |", table)
        self.assertIn("| `features` | 900 | 22500 | 11.2 | 2.000 | 8.00 | **2.00** |", table)
        # ln(11.25 µs ÷ 1.5 µs) ÷ ln 30.
        self.assertIn("`features` 0.59", table)

    def test_the_section_between_the_markers_is_replaced_and_the_rest_kept(self) -> None:
        doc = f"# B\n\nkept before\n\n{cost_model.BEGIN}\nold\n{cost_model.END}\n\nkept after\n"
        new = cost_model.replace_section(doc, f"{cost_model.BEGIN}\nnew\n{cost_model.END}")
        self.assertEqual(
            new, f"# B\n\nkept before\n\n{cost_model.BEGIN}\nnew\n{cost_model.END}\n\nkept after\n"
        )
        with self.assertRaises(SystemExit):
            cost_model.replace_section("no markers", "x")

    def test_main_writes_the_document_and_a_well_formed_svg(self) -> None:
        import xml.etree.ElementTree as ET

        counters = self.root / "counters.jsonl"
        counters.write_text("\n".join(json.dumps(c) for c in self.counters) + "\n")
        doc = self.root / "doc.md"
        doc.write_text(f"intro\n\n{cost_model.BEGIN}\n{cost_model.END}\n")
        svg = self.root / "plot.svg"
        cost_model.CENTRES["scaling_dp"]["K"] = 4
        try:
            cost_model.main(
                ["--criterion", str(self.root / "criterion"), "--counters", str(counters),
                 "--doc", str(doc), "--svg", str(svg), "--svg-link", "plot.svg",
                 "--commit", "abc1234", "--started", "17 Dec 2026 19:00", "--finished", "19:08",
                 "--load-before", "1.5", "--load-after", "2.0", "--steal", "3"]
            )
        finally:
            cost_model.CENTRES["scaling_dp"]["K"] = 5
        text = doc.read_text()
        self.assertTrue(text.startswith("intro\n\n"))
        self.assertIn("at commit `abc1234`", text)
        self.assertIn("| dp | K | 2, 4, 8 | 4.00, 16.0, 64.0 | **2.00** | 1.00 | 1.50 |", text)
        self.assertIn("![plan time against each factor, log–log](plot.svg)", text)
        root = ET.fromstring(svg.read_text())
        self.assertEqual(root.tag, "{http://www.w3.org/2000/svg}svg")
        self.assertEqual(len(root.findall("{http://www.w3.org/2000/svg}polyline")), 3)


if __name__ == "__main__":
    unittest.main()
