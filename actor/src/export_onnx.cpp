#include "skyforge/actor/export_onnx.h"

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "skyforge/actor/export.h"
#include "skyforge/actor/snapshot.h"

namespace skyforge::actor {

namespace {

// Snapshot text in a model string: printable ASCII only. Protobuf string fields must be UTF-8
// for most readers (Python's onnx rejects anything else), and the experiment name is free text.
std::string ascii_safe(const std::string& s) {
  std::string out;
  for (char c : s) {
    const auto u = static_cast<unsigned char>(c);
    out += (u >= 0x20 && u < 0x7f) || c == '\n' ? c : '?';
  }
  return out;
}

void add_metadata(onnx::ModelProto& m, const std::string& key, const std::string& value) {
  onnx::StringStringEntryProto* e = m.add_metadata_props();
  e->set_key(key);
  e->set_value(ascii_safe(value));
}

// A [batch, width] float graph input or output.
void set_batch_value_info(onnx::ValueInfoProto* v, const std::string& name, int width,
                          const std::string& doc) {
  v->set_name(name);
  v->set_doc_string(ascii_safe(doc));
  onnx::TypeProto_Tensor* t = v->mutable_type()->mutable_tensor_type();
  t->set_elem_type(onnx::TensorProto_DataType_FLOAT);
  t->mutable_shape()->add_dim()->set_dim_param(kOnnxBatchDim);
  t->mutable_shape()->add_dim()->set_dim_value(width);
}

onnx::NodeProto* add_node(onnx::GraphProto& g, const std::string& op, const std::string& name,
                          const std::vector<std::string>& inputs, const std::string& output) {
  onnx::NodeProto* n = g.add_node();
  n->set_op_type(op);
  n->set_name(name);
  for (const std::string& in : inputs) n->add_input(in);
  n->add_output(output);
  return n;
}

void add_int_attribute(onnx::NodeProto* n, const std::string& name, std::int64_t value) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto_AttributeType_INT);
  a->set_i(value);
}

// Initializers in the typed fields (float_data, double_data) rather than raw_data: no byte order
// to get wrong, and protobuf keeps each value's bits exactly.
void add_double_initializer(onnx::GraphProto& g, const std::string& name,
                            std::span<const double> values) {
  onnx::TensorProto* t = g.add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto_DataType_DOUBLE);
  t->add_dims(static_cast<std::int64_t>(values.size()));
  for (double v : values) t->add_double_data(v);
}

onnx::TensorProto* add_float_initializer(onnx::GraphProto& g, const std::string& name) {
  onnx::TensorProto* t = g.add_initializer();
  t->set_name(name);
  t->set_data_type(onnx::TensorProto_DataType_FLOAT);
  return t;
}

// obs -> (double(obs) - mean) / std -> float, Policy::act's order of operations and precision.
// Returns the name of the normalised (float) tensor.
std::string add_normaliser(onnx::GraphProto& g, const Policy& policy) {
  add_double_initializer(g, "norm_mean", policy.mean());
  add_double_initializer(g, "norm_std", policy.std());
  add_int_attribute(add_node(g, "Cast", "normalise/to_double", {kOnnxInput}, "obs_f64"), "to",
                    onnx::TensorProto_DataType_DOUBLE);
  add_node(g, "Sub", "normalise/sub_mean", {"obs_f64", "norm_mean"}, "obs_centred_f64");
  add_node(g, "Div", "normalise/div_std", {"obs_centred_f64", "norm_std"}, "obs_z_f64");
  add_int_attribute(add_node(g, "Cast", "normalise/to_float", {"obs_z_f64"}, "obs_z"), "to",
                    onnx::TensorProto_DataType_FLOAT);
  return "obs_z";
}

// Layer l: Gemm(x, W, b) with W stored [out][in] (transB = 1, the C header's row-major layout)
// then ReLU inside the network, tanh or nothing at the output; the last layer writes `action`.
// Returns the name of the layer's output.
std::string add_layer(onnx::GraphProto& g, const nn::Mlp& net, int l, const std::string& x,
                      bool tanh_out) {
  const std::string L = "layer" + std::to_string(l);
  const int in = net.layer_in(l), out = net.layer_out(l);
  const bool last = l == net.num_layers() - 1;
  const auto params = net.params();

  onnx::TensorProto* w = add_float_initializer(g, L + "/weight");
  w->add_dims(out);
  w->add_dims(in);
  // Mlp keeps W (out x in) column-major: W(r, c) at weight_offset + r + c * out.
  const float* wp = params.data() + net.weight_offset(l);
  for (int r = 0; r < out; ++r)
    for (int c = 0; c < in; ++c)
      w->add_float_data(wp[static_cast<std::size_t>(r) +
                           static_cast<std::size_t>(c) * static_cast<std::size_t>(out)]);
  onnx::TensorProto* b = add_float_initializer(g, L + "/bias");
  b->add_dims(out);
  const float* bp = params.data() + net.bias_offset(l);
  for (int r = 0; r < out; ++r) b->add_float_data(bp[r]);

  const bool linear_out = last && !tanh_out;
  const std::string affine = linear_out ? std::string(kOnnxOutput) : L + "/affine";
  add_int_attribute(add_node(g, "Gemm", L + "/gemm", {x, L + "/weight", L + "/bias"}, affine),
                    "transB", 1);
  if (linear_out) return affine;
  const std::string y = last ? std::string(kOnnxOutput) : L + "/relu";
  add_node(g, last ? "Tanh" : "Relu", L + (last ? "/tanh" : "/relu"), {affine}, y);
  return y;
}

}  // namespace

onnx::ModelProto export_onnx_model(const config::PolicySnapshot& s) {
  const Policy policy = policy_from_snapshot(s);  // the same checks as loading (throws)
  const nn::Mlp& net = policy.network();
  const bool tanh_out = net.spec().output == nn::Output::kTanh;

  std::string arch = std::to_string(net.inputs());
  for (int l = 0; l < net.num_layers(); ++l) (arch += '-') += std::to_string(net.layer_out(l));
  const std::string activation = tanh_out ? "tanh" : "linear";

  onnx::ModelProto m;
  m.set_ir_version(kOnnxIrVersion);
  onnx::OperatorSetIdProto* opset = m.add_opset_import();
  opset->set_domain("");  // the default ai.onnx operator set
  opset->set_version(kOnnxOpset);
  m.set_producer_name("skyforge_export");
  m.set_model_version(s.has_version() ? static_cast<std::int64_t>(s.version()) : 0);
  m.set_doc_string(
      "Skyforge policy " + arch + " (hidden ReLU, output " + activation +
      "). Input obs: raw observations as the simulator produces them, normalised "
      "inside as (obs - mean) / std in double, exactly as skyforge::actor::Policy::act "
      "does; output action: the policy's action for each observation.");
  add_metadata(m, "skyforge.algorithm", s.algorithm().empty() ? "(none)" : s.algorithm());
  add_metadata(m, "skyforge.version", s.has_version() ? std::to_string(s.version()) : "(none)");
  add_metadata(m, "skyforge.env_steps",
               s.has_env_steps() ? std::to_string(s.env_steps()) : "(none)");
  add_metadata(m, "skyforge.stage", s.has_stage() ? std::to_string(s.stage()) : "(none)");
  add_metadata(m, "skyforge.experiment", s.experiment().empty() ? "(none)" : s.experiment());
  add_metadata(m, "skyforge.layers", arch + " (hidden ReLU, output " + activation + ")");
  add_metadata(m, "skyforge.observation", describe_observation(s, net.inputs()));
  add_metadata(m, "skyforge.action", describe_action(s, net.outputs(), tanh_out));

  onnx::GraphProto& g = *m.mutable_graph();
  g.set_name("skyforge_policy");
  set_batch_value_info(g.add_input(), kOnnxInput, net.inputs(),
                       "Raw observations, one row each: " + describe_observation(s, net.inputs()));
  set_batch_value_info(g.add_output(), kOnnxOutput, net.outputs(),
                       "Actions, one row each: " + describe_action(s, net.outputs(), tanh_out));
  std::string x = add_normaliser(g, policy);
  for (int l = 0; l < net.num_layers(); ++l) x = add_layer(g, net, l, x, tanh_out);
  return m;
}

std::string export_onnx(const config::PolicySnapshot& s) {
  std::string bytes;
  if (!export_onnx_model(s).SerializeToString(&bytes))
    throw std::runtime_error("export_onnx: the ONNX model could not be serialised");
  return bytes;
}

}  // namespace skyforge::actor
