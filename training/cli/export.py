"""``pkm export POLICY --onnx OUT.onnx``: a shipped policy (normalisation + network) as one ONNX file."""

from __future__ import annotations

from baselines.onnx_export import export_onnx


def configure(parser) -> None:
    """Add the options of ``pkm export``."""
    parser.add_argument("policy", help="a saved policy folder (a network alone: no shield, no fallback)")
    parser.add_argument("--onnx", required=True, metavar="OUT.onnx", help="the ONNX file to write")
    parser.add_argument("--force", action="store_true", help="replace an existing OUT file")


def run(args) -> int:
    """Write the file; input ``observation`` (n, D) float32, output ``action`` (n, A) float32."""
    path = export_onnx(args.policy, args.onnx, force=args.force)
    print(f"{path}: written (input 'observation' (n, D) float32 raw env observations, output 'action' (n, A))")
    return 0
