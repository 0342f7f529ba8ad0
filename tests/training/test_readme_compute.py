"""docs/results.md's compute ratios (policy against planning, per task) are those of the benchmark output named."""

import re

from training import BEST_NETWORK

from .helpers import ROOT, results_paragraph

# README: "`NAME` 127x / 69x less than `optimal` (373x / 380x less than `ddp-effort`)" or "`NAME` 195x / 107x (...)"
QUOTE = re.compile(r"`([\w-]+)` (\d+)x / (\d+)x(?: less than `optimal`)? "
                   r"\((\d+)x / (\d+)x(?: less than `ddp-effort`)?\)")
# benchmarks/bench_policies.py: "NAME: ... per task; ddp-effort ...: 373x / 380x; optimal ...: 127x / 69x"
RESULT = re.compile(r"^([\w:-]+): .* per task; ddp-effort [^:]*: (\d+)x / (\d+)x; optimal [^:]*: (\d+)x / (\d+)x$")


def test_readme_compute_ratios_are_the_named_benchmark_runs():
    para = results_paragraph("Compute per task against planning")
    files = [f for f in re.findall(r"`(benchmarks/results/bench_policies_[\w-]+\.txt)`", para)
             if not f.endswith("_repeats.txt")]
    assert len(files) == 1, "the paragraph names exactly one benchmark output (besides its repeats)"
    ratios = {}
    for line in (ROOT / files[0]).read_text().splitlines():
        m = RESULT.match(line.strip())
        if m:
            name, d_mean, d_med, o_mean, o_med = m.groups()
            ratios[name] = (o_mean, o_med, d_mean, d_med)
    quotes = QUOTE.findall(para)
    assert len(quotes) >= 3, "docs/results.md quotes the compute of the learned policies"
    for name, *quoted in quotes:
        assert name in ratios, f"{name} is not in {files[0]}"
        assert tuple(quoted) == ratios[name], f"docs/results.md: {name} {quoted} != {files[0]} {ratios[name]}"


def test_the_repeated_runs_quoted_are_those_of_the_named_file():
    """docs/results.md's median ratios of the repeated runs: each policy's, in order, from the file it names."""
    para = results_paragraph("Compute per task against planning")
    files = re.findall(r"`(benchmarks/results/bench_policies_[\w-]+_repeats\.txt)`", para)
    assert len(files) == 1, "the paragraph names exactly one file of repeated runs"
    medians = {}
    for line in (ROOT / files[0]).read_text().splitlines():
        m = re.match(r"^([\w:-]+): .* per task; optimal [^:]*: \d+x / (\d+)x$", line.strip())
        if m:
            medians.setdefault(m.group(1), []).append(m.group(2))
    assert len(medians[BEST_NETWORK]) == 3
    for name, runs in medians.items():
        if f"`{name}` " in para.split(files[0])[1]:
            quote = f"`{name}` {runs[0]}x, {runs[1]}x and {runs[2]}x"
            assert quote in " ".join(para.split()), f"docs/results.md does not quote {quote!r} from {files[0]}"


def test_the_onnx_latency_quoted_is_that_of_the_named_file():
    """docs/results.md's per-observation latency of the distilled network: the medians of the JSON it names."""
    import json

    para = results_paragraph("Compute per task against planning")
    files = re.findall(r"(benchmarks/results/onnx_latency_[\w-]+\.json)", para)
    assert len(files) == 1, "the paragraph names exactly one latency file"
    row = {r["policy"]: r for r in json.loads((ROOT / files[0]).read_text())}[BEST_NETWORK]
    quoted = f"{row['compiled']['median_us']:.1f} us in the project's compiled pass and " \
             f"{row['onnxruntime']['median_us']:.1f} us in onnxruntime"
    assert quoted in para, f"docs/results.md does not quote {quoted!r} from {files[0]}"


def test_the_history_quotes_the_compiled_call_benchmark():
    """docs/history.md's figures of the packed compiled call: the lines of the benchmark output it names."""
    doc = " ".join((ROOT / "docs" / "history.md").read_text().split())
    start = doc.index("The compiled pass of one observation took")
    para = doc[start:doc.index("short of the 200x", start)]
    name = re.search(r"`(benchmarks/results/bench_compiled_call_[\w-]+\.txt)`", para).group(1)
    rows = {}
    for line in (ROOT / name).read_text().splitlines():
        m = re.match(r"([\w-]+): unpacked call median ([\d.]+) us, packed call ([\d.]+) us, predict ([\d.]+) us"
                     r".*same bits: True; predict after writing 4 MB: median ([\d.]+) us", line)
        if m:
            rows[m.group(1)] = m.groups()[1:]
    d, e = rows["distil-accel-ensemble"], rows["ensemble-accel-optimal-horizon"]
    for quote in (f"takes {d[0]} us (median), the packed one {d[1]} us, the whole `predict` {d[2]} us",
                  f"{e[0]}, {e[1]} and {e[2]} us", f"`predict` then takes {d[3]} us"):
        assert quote in para, f"docs/history.md does not quote {quote!r} from {name}"


def test_the_int16_paragraph_quotes_the_weight_format_benchmark():
    """docs/learning.md's int16 per-step figures: the summary of the benchmark output it names."""
    import json

    doc = " ".join((ROOT / "docs" / "learning.md").read_text().split())
    para = doc[doc.index("**int16 weights.**"):doc.index("## Beat the leaderboard")]
    name = re.search(r"(benchmarks/results/weight_formats_[\w-]+\.json)", para).group(1)
    s = json.loads((ROOT / name).read_text())["summary"]
    quote = (f"{s['int16_median_per_step_us']:.1f} us per step median against {s['float32_median_per_step_us']:.1f} "
             f"us ({100 * s['per_step_change']:.0f} %), the same outcome on {s['same_outcome']} of the {s['n']} tasks")
    assert quote in para, f"docs/learning.md does not quote {quote!r} from {name}"
