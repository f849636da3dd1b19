#!/usr/bin/env python3
"""Checks an ONNX model with onnx.checker (full check: shapes must infer, strictly) and runs it on
observations with a small numpy interpreter of the operators Skyforge's exporter uses, following
the ONNX operator specification (onnx 1.12 has no onnx.reference module).

Usage: onnx_eval.py MODEL OBS_TXT OUT_TXT
  OBS_TXT: one observation per line (whitespace-separated floats); OUT_TXT: one action per line
  (%.9g, exact for a float32). Prints one line describing the model. Exit status: 0 ok, 2 the
  model or the input is invalid, 1 other errors.
"""
import sys

import numpy as np
import onnx
from onnx import TensorProto, checker, helper, numpy_helper, shape_inference

# ONNX element types the interpreter handles.
DTYPES = {TensorProto.FLOAT: np.float32, TensorProto.DOUBLE: np.float64}


def attrs(node):
    return {a.name: helper.get_attribute_value(a) for a in node.attribute}


def gemm(a, b, c=None, alpha=1.0, beta=1.0, transA=0, transB=0):
    # Y = alpha * A' B' + beta * C, in the inputs' type (numpy keeps float32 as float32).
    a = a.T if transA else a
    b = b.T if transB else b
    y = a @ b
    if alpha != 1.0:
        y = y * a.dtype.type(alpha)
    if c is not None:
        y = y + (c if beta == 1.0 else c * c.dtype.type(beta))
    return y


def run_node(node, env):
    x = [env[name] if name else None for name in node.input]
    a = attrs(node)
    op = node.op_type
    if op == "Cast":
        return x[0].astype(DTYPES[a["to"]])
    if op in ("Add", "Sub", "Mul", "Div"):
        if x[0].dtype != x[1].dtype:
            raise ValueError(f"{node.name}: {op} of {x[0].dtype} and {x[1].dtype}")
        return {"Add": np.add, "Sub": np.subtract, "Mul": np.multiply, "Div": np.divide}[op](x[0], x[1])
    if op == "MatMul":
        return np.matmul(x[0], x[1])
    if op == "Gemm":
        return gemm(*x, **a)
    if op == "Relu":
        return np.maximum(x[0], x[0].dtype.type(0))
    if op == "Tanh":
        return np.tanh(x[0])
    raise ValueError(f"operator {op} ({node.name}) not implemented by this interpreter")


def evaluate(model, obs):
    g = model.graph
    env = {t.name: numpy_helper.to_array(t) for t in g.initializer}
    (inp,) = [i for i in g.input if i.name not in env]
    env[inp.name] = obs.astype(DTYPES[inp.type.tensor_type.elem_type])
    for node in g.node:  # the checker verified the nodes are topologically sorted
        (out,) = node.output
        env[out] = run_node(node, env)
    (output,) = g.output
    y = env[output.name]
    if y.dtype != DTYPES[output.type.tensor_type.elem_type] or y.shape[0] != obs.shape[0]:
        raise ValueError(f"output {output.name}: {y.dtype} {y.shape}, not as declared")
    return y


def shape_of(value_info):
    return [d.dim_param or d.dim_value for d in value_info.type.tensor_type.shape.dim]


def main():
    if len(sys.argv) != 4:
        print(__doc__.strip().splitlines()[2], file=sys.stderr)
        return 2
    model_path, obs_path, out_path = sys.argv[1:]
    try:
        model = onnx.load(model_path)
        checker.check_model(model, full_check=True)
        # The declared output shape must also be what shape inference derives from the graph.
        inferred = shape_inference.infer_shapes(model, check_type=True, strict_mode=True)
        if shape_of(inferred.graph.output[0]) != shape_of(model.graph.output[0]):
            raise ValueError(f"inferred output shape {shape_of(inferred.graph.output[0])}, declared "
                             f"{shape_of(model.graph.output[0])}")
        obs = np.loadtxt(obs_path, dtype=np.float32, ndmin=2)
    except (onnx.checker.ValidationError, onnx.shape_inference.InferenceError, ValueError, OSError) as e:
        print(f"onnx_eval: {model_path}: {e}", file=sys.stderr)
        return 2
    ops = sorted({n.op_type for n in model.graph.node})
    print(f"onnx_eval: onnx.checker ok (onnx {onnx.__version__}, IR {model.ir_version}, opset "
          f"{model.opset_import[0].version}); {model.graph.input[0].name} {shape_of(model.graph.input[0])} -> "
          f"{model.graph.output[0].name} {shape_of(inferred.graph.output[0])}; ops {' '.join(ops)}")
    y = evaluate(model, obs)
    np.savetxt(out_path, y, fmt="%.9g")
    return 0


if __name__ == "__main__":
    sys.exit(main())
