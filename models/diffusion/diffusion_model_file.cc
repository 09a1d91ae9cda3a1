#include "models/diffusion/diffusion_model_file.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "models/atomic_output.h"
#include "models/strict_json.h"

namespace glimpse {
namespace {

constexpr char kMagic[8] = {'G', 'L', 'M', 'P', 'S', 'D', 'P', '\n'};

template <typename T>
void AppendRaw(std::string& out, const T& value) {
  out.append(reinterpret_cast<const char*>(&value), sizeof(T));
}

nlohmann::json HeaderJson(const DiffusionModel& m) {
  nlohmann::json h;
  h["unet"] = {{"action_dim", m.unet.action_dim},   {"horizon", m.unet.horizon},
               {"cond_dim", m.unet.cond_dim},       {"down_dims", m.unet.down_dims},
               {"kernel_size", m.unet.kernel_size}, {"groups", m.unet.groups},
               {"step_embed_dim", m.unet.step_embed_dim},
               {"conditioning", UnetConditioningName(m.unet.conditioning)}};
  if (m.unet.conditioning == UnetConditioning::kCrossAttention) {
    h["unet"]["attention_heads"] = m.unet.attention_heads;
    h["unet"]["cond_tokens"] = m.unet.cond_tokens;
    h["unet"]["token_dim"] = m.unet.token_dim;
  }
  h["observation"] = {{"observation_steps", m.observation.observation_steps},
                      {"max_obstacles", m.observation.max_obstacles},
                      {"position_scale", m.observation.position_scale},
                      {"obstacle_scale", m.observation.obstacle_scale},
                      {"frame", PolicyFrameName(m.observation.frame)}};
  h["normalizer"] = {{"min", m.normalizer.min()}, {"max", m.normalizer.max()}};
  h["policy"] = {{"action_space", "displacement"},
                 {"action_stride", m.policy.action_stride},
                 {"body_fixed_sensor", m.policy.body_fixed_sensor},
                 {"executed_actions", m.policy.executed_actions},
                 {"diffusion_steps", m.policy.diffusion_steps},
                 {"sampler", m.policy.sampler}};
  h["training"] = nlohmann::json::parse(m.training_json);
  nlohmann::json tensors = nlohmann::json::array();
  int64_t offset = 0;
  for (const auto& [name, tensor] : m.weights) {
    tensors.push_back({{"name", name}, {"shape", tensor.shape}, {"offset", offset}});
    offset += tensor.numel();
  }
  h["tensors"] = tensors;
  return h;
}

}  // namespace

bool DiffusionModel::IsValid(std::string* why) const {
  auto fail = [&](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (!unet.IsValid(why) || !observation.IsValid(why)) return false;
  if (unet.cond_dim != observation.cond_dim())
    return fail("unet.cond_dim = " + std::to_string(unet.cond_dim) +
                " but the observation encoder gives " + std::to_string(observation.cond_dim()));
  if (normalizer.dim() != unet.action_dim)
    return fail("normalizer has " + std::to_string(normalizer.dim()) +
                " dimensions; unet.action_dim is " + std::to_string(unet.action_dim));
  // A range whose width overflows unnormalises every plan to NaN.
  for (int k = 0; k < normalizer.dim(); ++k)
    if (!std::isfinite(normalizer.max()[k] - normalizer.min()[k]))
      return fail("normalizer entry " + std::to_string(k) + " has a range wider than a double");
  if (unet.action_dim != 3)
    return fail("unet.action_dim = " + std::to_string(unet.action_dim) +
                "; displacement actions (dx, dy, dpsi) have 3");
  if (policy.action_stride < 1 || policy.action_stride > kMaxActionStride)
    return fail("policy.action_stride = " + std::to_string(policy.action_stride) +
                "; must be in [1, " + std::to_string(kMaxActionStride) + "]");
  if (policy.executed_actions < 1 || policy.executed_actions > unet.horizon)
    return fail("policy.executed_actions = " + std::to_string(policy.executed_actions) +
                "; must be in [1, horizon = " + std::to_string(unet.horizon) + "]");
  if (policy.diffusion_steps < 2)
    return fail("policy.diffusion_steps = " + std::to_string(policy.diffusion_steps) +
                "; must be >= 2");
  for (const auto& [name, tensor] : weights) {
    if (static_cast<int64_t>(tensor.values.size()) != tensor.numel())
      return fail("tensor " + name + " holds " + std::to_string(tensor.values.size()) +
                  " values for its shape of " + std::to_string(tensor.numel()));
  }
  return true;
}

void WriteDiffusionModel(const std::string& path, const DiffusionModel& model,
                         bool overwrite) {
  std::string why;
  if (!model.IsValid(&why)) throw std::runtime_error(path + ": not written: " + why);
  const std::string header = HeaderJson(model).dump();
  std::string out(kMagic, sizeof(kMagic));
  AppendRaw(out, kDiffusionModelFormatVersion);
  AppendRaw(out, static_cast<uint64_t>(header.size()));
  out += header;
  for (const auto& [name, tensor] : model.weights)
    out.append(reinterpret_cast<const char*>(tensor.values.data()),
               tensor.values.size() * sizeof(float));
  WriteFileAtomically(path, out, overwrite, IsDiffusionModelFile);
}

bool IsDiffusionModelFile(const std::string& path) {
  return FileStartsWith(path, std::string_view(kMagic, sizeof(kMagic)));
}

DiffusionModel ReadDiffusionModel(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open the model file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string bytes = buffer.str();
  auto fail = [&](const std::string& what) {
    return std::runtime_error(path + ": not a glimpse diffusion model: " + what);
  };
  if (bytes.size() < 20 || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    throw fail("missing the GLMPSDP magic bytes");
  uint32_t version = 0;
  uint64_t header_size = 0;
  std::memcpy(&version, bytes.data() + 8, sizeof(version));
  std::memcpy(&header_size, bytes.data() + 12, sizeof(header_size));
  if (version != kDiffusionModelFormatVersion)
    throw std::runtime_error(path + ": model format version " + std::to_string(version) +
                             "; this build reads version " +
                             std::to_string(kDiffusionModelFormatVersion));
  if (header_size > bytes.size() - 20) throw fail("header length runs past the end of the file");

  nlohmann::json h;
  try {
    h = ParseStrictJson(bytes.substr(20, header_size));
  } catch (const std::invalid_argument& e) {
    throw fail(std::string("header: ") + e.what());
  }
  DiffusionModel m;
  try {
    // Header fields by dotted name, so that a missing key or a wrong type names its
    // field, and a number that is not an integer is not cut to one.
    auto field = [&](const std::string& dotted) -> const nlohmann::json& {
      const nlohmann::json* node = &h;
      for (size_t start = 0;;) {
        const size_t dot = dotted.find('.', start);
        const std::string key = dotted.substr(start, dot == std::string::npos ? dot : dot - start);
        if (!node->is_object() || !node->contains(key))
          throw fail("header field '" + dotted + "' is missing");
        node = &(*node)[key];
        if (dot == std::string::npos) return *node;
        start = dot + 1;
      }
    };
    auto integer_of = [&](const nlohmann::json& v, const std::string& name) {
      if (!v.is_number_integer() || v.get<int64_t>() < std::numeric_limits<int>::min() ||
          v.get<int64_t>() > std::numeric_limits<int>::max())
        throw fail("header field '" + name + "' is not an integer");
      return static_cast<int>(v.get<int64_t>());
    };
    auto integer = [&](const std::string& name) { return integer_of(field(name), name); };
    auto integers = [&](const std::string& name) {
      const nlohmann::json& v = field(name);
      if (!v.is_array()) throw fail("header field '" + name + "' is not an array");
      std::vector<int> out;
      for (const nlohmann::json& e : v) out.push_back(integer_of(e, name));
      return out;
    };
    auto number = [&](const std::string& name) {
      const nlohmann::json& v = field(name);
      if (!v.is_number()) throw fail("header field '" + name + "' is not a number");
      return v.get<double>();
    };
    auto text = [&](const std::string& name) {
      const nlohmann::json& v = field(name);
      if (!v.is_string()) throw fail("header field '" + name + "' is not a string");
      return v.get<std::string>();
    };
    m.unet.action_dim = integer("unet.action_dim");
    m.unet.horizon = integer("unet.horizon");
    m.unet.cond_dim = integer("unet.cond_dim");
    m.unet.down_dims = integers("unet.down_dims");
    m.unet.kernel_size = integer("unet.kernel_size");
    m.unet.groups = integer("unet.groups");
    m.unet.step_embed_dim = integer("unet.step_embed_dim");
    const auto& u = field("unet");
    // Absent in files written before cross-attention existed: those are FiLM.
    const std::string conditioning = u.value("conditioning", std::string("film"));
    if (!ParseUnetConditioning(conditioning, &m.unet.conditioning))
      throw fail("unet.conditioning = '" + conditioning +
                 "'; this build knows 'film' and 'cross_attention'");
    if (m.unet.conditioning == UnetConditioning::kCrossAttention) {
      m.unet.attention_heads = integer("unet.attention_heads");
      m.unet.cond_tokens = integer("unet.cond_tokens");
      m.unet.token_dim = integer("unet.token_dim");
    }
    const auto& o = field("observation");
    m.observation.observation_steps = integer("observation.observation_steps");
    m.observation.max_obstacles = integer("observation.max_obstacles");
    m.observation.position_scale = number("observation.position_scale");
    m.observation.obstacle_scale = number("observation.obstacle_scale");
    // Absent in files written before the agent frame existed: those are world.
    const std::string frame = o.value("frame", std::string("world"));
    if (!ParsePolicyFrame(frame, &m.observation.frame))
      throw fail("observation.frame = '" + frame + "'; this build knows 'world', 'agent' and 'goal'");
    const auto& n = h.at("normalizer");
    m.normalizer = ActionNormalizer(n.at("min").get<std::vector<double>>(),
                                    n.at("max").get<std::vector<double>>());
    if (text("policy.action_space") != "displacement")
      throw fail("policy.action_space is not 'displacement'");
    m.policy.action_stride = integer("policy.action_stride");
    if (!field("policy.body_fixed_sensor").is_boolean())
      throw fail("header field 'policy.body_fixed_sensor' is not true or false");
    m.policy.body_fixed_sensor = field("policy.body_fixed_sensor").get<bool>();
    m.policy.executed_actions = integer("policy.executed_actions");
    m.policy.diffusion_steps = integer("policy.diffusion_steps");
    m.policy.sampler = text("policy.sampler");
    m.training_json = h.at("training").dump();
    const size_t data_begin = 20 + header_size;
    const size_t available = (bytes.size() - data_begin) / sizeof(float);
    size_t used = 0;
    for (const auto& t : h.at("tensors")) {
      FloatTensor tensor;
      const std::string name = t.at("name").get<std::string>();
      tensor.shape = t.at("shape").get<std::vector<int64_t>>();
      const int64_t offset = t.at("offset").get<int64_t>();
      // The writer lays the tensors end to end in the header's order: a tensor that
      // overlaps another, leaves a gap or repeats a name is a damaged file, even when
      // the sizes add up.
      if (m.weights.count(name)) throw fail("tensor " + name + " appears twice");
      if (offset != static_cast<int64_t>(used))
        throw fail("tensor " + name + " starts at value " + std::to_string(offset) +
                   ", not where the one before it ends (" + std::to_string(used) + ")");
      // Counted without overflow: every dimension >= 0, the product within the file.
      int64_t count = 1;
      for (const int64_t d : tensor.shape) {
        if (d < 0) throw fail("tensor " + name + " has a negative dimension");
        if (d > 0 && count > static_cast<int64_t>(available) / d) {
          count = -1;
          break;
        }
        count *= d;
      }
      if (count < 0 || static_cast<size_t>(offset) + static_cast<size_t>(count) > available)
        throw fail("tensor " + name + " runs past the end of the file (cut short?)");
      tensor.values.resize(static_cast<size_t>(count));
      std::memcpy(tensor.values.data(), bytes.data() + data_begin + offset * sizeof(float),
                  count * sizeof(float));
      used += static_cast<size_t>(count);
      m.weights.emplace(name, std::move(tensor));
    }
    if (used * sizeof(float) != bytes.size() - data_begin)
      throw fail("the file holds " + std::to_string(bytes.size() - data_begin) +
                 " bytes of values; its header describes " + std::to_string(used * sizeof(float)));
  } catch (const nlohmann::json::exception& e) {
    throw fail(std::string("header: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw fail(e.what());
  }
  std::string why;
  if (!m.IsValid(&why)) throw fail(why);
  return m;
}

}  // namespace glimpse
