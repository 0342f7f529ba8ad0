"""docs/results.md's compute ratios (policy against planning, per task) are those of the benchmark output named."""

import re

from .helpers import ROOT, results_paragraph

# README: "`NAME` 127x / 69x less than `optimal` (373x / 380x less than `ddp-effort`)" or "`NAME` 195x / 107x (...)"
QUOTE = re.compile(r"`([\w-]+)` (\d+)x / (\d+)x(?: less than `optimal`)? "
                   r"\((\d+)x / (\d+)x(?: less than `ddp-effort`)?\)")
# benchmarks/bench_policies.py: "NAME: ... per task; ddp-effort ...: 373x / 380x; optimal ...: 127x / 69x"
RESULT = re.compile(r"^([\w:-]+): .* per task; ddp-effort [^:]*: (\d+)x / (\d+)x; optimal [^:]*: (\d+)x / (\d+)x$")


def test_readme_compute_ratios_are_the_named_benchmark_runs():
    para = results_paragraph("Compute per task against planning")
    files = re.findall(r"`(benchmarks/results/bench_policies_[\w-]+\.txt)`", para)
    assert len(files) == 1, "the paragraph names exactly one benchmark output"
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


def test_the_onnx_latency_quoted_is_that_of_the_named_file():
    """docs/results.md's per-observation latency of the distilled network: the medians of the JSON it names."""
    import json

    para = results_paragraph("Compute per task against planning")
    files = re.findall(r"(benchmarks/results/onnx_latency_[\w-]+\.json)", para)
    assert len(files) == 1, "the paragraph names exactly one latency file"
    row = {r["policy"]: r for r in json.loads((ROOT / files[0]).read_text())}["distil-accel-ensemble"]
    quoted = f"{row['compiled']['median_us']:.1f} us in the project's compiled pass and " \
             f"{row['onnxruntime']['median_us']:.1f} us in onnxruntime"
    assert quoted in para, f"docs/results.md does not quote {quoted!r} from {files[0]}"
