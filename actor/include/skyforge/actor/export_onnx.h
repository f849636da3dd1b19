// Policy export as an ONNX model (for runtimes such as ONNX Runtime, TensorRT, OpenVINO): a
// trained PolicySnapshot as one graph that computes what actor::Policy::act computes for a batch
// of raw observations, the normaliser folded in:
//   obs [batch, obs_dim] float -> Cast double -> Sub mean -> Div std -> Cast float (Policy::act)
//   -> Gemm (W [out, in], transB = 1, + b) -> Relu ... -> Gemm -> Tanh (or linear)
//   -> action [batch, action_dim] float.
// The normaliser stays in double (as in Policy::act and the C header) rather than being folded
// into the first layer's weights: folding would change the float rounding, most for observations
// far from the normaliser's mean. Opset 13, IR version 7: loadable by ONNX >= 1.8 and ONNX
// Runtime >= 1.6.
#pragma once

#include <string>

#include "onnx/onnx.pb.h"
#include "skyforge/config/policy.pb.h"

namespace skyforge::actor {

inline constexpr int kOnnxOpset = 13;
inline constexpr int kOnnxIrVersion = 7;
inline constexpr const char* kOnnxInput = "obs";
inline constexpr const char* kOnnxOutput = "action";
inline constexpr const char* kOnnxBatchDim = "batch";

// The model. Validates the snapshot with policy_from_snapshot (std::runtime_error). Weights and
// biases are float initializers holding the snapshot's values bit for bit, the normaliser's
// mean and std double initializers; the snapshot's provenance (algorithm, version, steps, ...)
// and the observation and action layouts are in metadata_props and doc strings.
onnx::ModelProto export_onnx_model(const config::PolicySnapshot& s);

// export_onnx_model serialised (the bytes of a .onnx file).
std::string export_onnx(const config::PolicySnapshot& s);

}  // namespace skyforge::actor
