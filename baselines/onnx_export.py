"""A shipped policy as one ONNX graph: its observation normalisation, its network(s) and its action bounds.

:func:`export_onnx` writes the deterministic action of a policy folder (the numpy copy of its actor,
``actor.npz``: see :mod:`baselines.numpy_policy`) as an ONNX model with one input ``observation`` (n, D) float32
(the env's raw observation) and one output ``action`` (n, A) float32:

1. ``clip((obs - mean) / sqrt(var + epsilon), -clip, clip)`` in float64, then float32 (the same arithmetic as
   :meth:`baselines.normalization.ObsNormalizer.normalize`);
2. per ensemble member, the MLP (``MatMul + Add`` and the activation per layer, on the float32 weights in
   float64, so that the file's own round-off is far below the project's float32 pass) and the action bounds:
   PPO's Gaussian mean clipped to them, SAC's tanh squashing unscaled to them;
3. the mean over the members (``Sum`` then ``Div``), as float32.

Needs ``onnx`` (extra ``onnx``); onnxruntime runs the file (``tests/baselines/test_onnx_export.py`` checks its
actions against the project's compiled forward pass to 1e-6 on 10,000 recorded observations;
``benchmarks/bench_onnx_latency.py`` times one observation in each). A policy folder with a model-based
filter (a shield, a verified fallback) or a stroke guard has more than a network at run time: refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import CheckpointError, OutputExistsError, require
from .numpy_policy import load_numpy_policy

__all__ = ["export_onnx", "OPSET"]

#: the ONNX opset written
OPSET = 17
#: the activation names of :mod:`baselines.actors` -> ONNX operators (an ELU / LeakyReLU with their defaults)
_ACT = {"Tanh": ("Tanh", {}), "ReLU": ("Relu", {}), "Identity": ("Identity", {}), "ELU": ("Elu", {"alpha": 1.0}),
        "LeakyReLU": ("LeakyRelu", {"alpha": 0.01})}


def export_onnx(folder, out, *, force: bool = False) -> Path:
    """Write the policy folder ``folder`` as the ONNX model ``out`` (see the module docstring); returns ``out``.

    An existing ``out`` is kept (:class:`OutputExistsError`) unless ``force``.
    """
    onnx = require("onnx", "onnx")
    from onnx import TensorProto, helper, numpy_helper

    out = Path(out)
    if out.exists() and not force:
        raise OutputExistsError(f"{str(out)!r} exists; pass force=True (--force) to replace it")
    policy = load_numpy_policy(folder)
    if policy.guard is not None:
        raise CheckpointError(f"policy {policy.name!r} has a stroke guard after its network: not a network alone, "
                              "no ONNX export")
    norm = policy.normalizer
    D = int(policy.observation_space.shape[0])
    A = int(policy.action_space.shape[0])
    inits, nodes = [], []

    def const(name, value, dtype=np.float32):
        inits.append(numpy_helper.from_array(np.asarray(value, dtype=dtype), name))
        return name

    std = np.sqrt(np.asarray(norm.var, np.float64) + norm.epsilon)
    nodes += [helper.make_node("Cast", ["observation"], ["obs64"], to=TensorProto.DOUBLE),
              helper.make_node("Sub", ["obs64", const("mean", norm.mean, np.float64)], ["centred"]),
              helper.make_node("Div", ["centred", const("std", std, np.float64)], ["scaled"]),
              helper.make_node("Clip", ["scaled", const("clip_lo", -norm.clip, np.float64),
                                        const("clip_hi", norm.clip, np.float64)], ["clipped"]),
              helper.make_node("Cast", ["clipped"], ["z32"], to=TensorProto.FLOAT),       # float32, as the project
              helper.make_node("Cast", ["z32"], ["z"], to=TensorProto.DOUBLE)]
    f64 = np.float64
    low, high = const("low", policy.actors[0].low, f64), const("high", policy.actors[0].high, f64)
    outputs = []
    for k, actor in enumerate(policy.actors):
        x = "z"
        for i, (W, b, act) in enumerate(actor.layers):
            y = f"m{k}_l{i}"
            Wt = np.asarray(W, np.float32).T.astype(f64)          # the float32 weights, computed in float64
            nodes += [helper.make_node("MatMul", [x, const(f"m{k}_W{i}", Wt, f64)], [y + "_mm"]),
                      helper.make_node("Add", [y + "_mm", const(f"m{k}_b{i}", np.asarray(b, np.float32), f64)],
                                       [y + "_lin"])]
            if act not in _ACT:
                raise CheckpointError(f"policy {policy.name!r}: activation {act!r} has no ONNX export")
            op, attrs = _ACT[act]
            nodes.append(helper.make_node(op, [y + "_lin"], [y], **attrs))
            x = y
        if actor.squash:                                  # SAC: low + (tanh(x) + 1) / 2 (high - low)
            nodes += [helper.make_node("Tanh", [x], [f"m{k}_t"]),
                      helper.make_node("Add", [f"m{k}_t", const(f"m{k}_one", 1.0, f64)], [f"m{k}_t1"]),
                      helper.make_node("Mul", [f"m{k}_t1", const(f"m{k}_half_span", 0.5 * (actor.high - actor.low),
                                                                  f64)], [f"m{k}_ts"]),
                      helper.make_node("Add", [f"m{k}_ts", low], [f"m{k}_sq"])]
            x = f"m{k}_sq"
        nodes += [helper.make_node("Max", [x, low], [f"m{k}_above"]),            # the bounds per axis: Max, Min
                  helper.make_node("Min", [f"m{k}_above", high], [f"m{k}_action"])]
        outputs.append(f"m{k}_action")
    nodes += [helper.make_node("Sum", outputs, ["action_sum"]),        # the mean over the members (Mean has no
              helper.make_node("Div", ["action_sum", const("members", float(len(outputs)), f64)], ["action64"]),
              helper.make_node("Cast", ["action64"], ["action"], to=TensorProto.FLOAT)]   # float64 kernel in ORT)
    graph = helper.make_graph(nodes, f"pkm-policy {policy.name}",
                              [helper.make_tensor_value_info("observation", TensorProto.FLOAT, ["n", D])],
                              [helper.make_tensor_value_info("action", TensorProto.FLOAT, ["n", A])], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="pkm-env")
    model.doc_string = (f"pkm-env policy {policy.name!r}: raw env observation (n, {D}) -> action (n, {A}) in "
                        f"[-1, 1] ({policy.meta.get('action_mode', 'velocity')} action mode); env settings "
                        f"{policy.meta.get('env_kwargs') or {}}")
    onnx.checker.check_model(model)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(model.SerializeToString())
    return out
