#include "models/diffusion/diffusion_model_file.h"

#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "models/atomic_output.h"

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
  if (unet.action_dim != 3)
    return fail("unet.action_dim = " + std::to_string(unet.action_dim) +
                "; displacement actions (dx, dy, dpsi) have 3");
  if (policy.action_stride < 1)
    return fail("policy.action_stride = " + std::to_string(policy.action_stride) + "; must be >= 1");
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

  DiffusionModel m;
  try {
    const nlohmann::json h = nlohmann::json::parse(bytes.substr(20, header_size));
    const auto& u = h.at("unet");
    m.unet.action_dim = u.at("action_dim").get<int>();
    m.unet.horizon = u.at("horizon").get<int>();
    m.unet.cond_dim = u.at("cond_dim").get<int>();
    m.unet.down_dims = u.at("down_dims").get<std::vector<int>>();
    m.unet.kernel_size = u.at("kernel_size").get<int>();
    m.unet.groups = u.at("groups").get<int>();
    m.unet.step_embed_dim = u.at("step_embed_dim").get<int>();
    // Absent in files written before cross-attention existed: those are FiLM.
    const std::string conditioning = u.value("conditioning", std::string("film"));
    if (!ParseUnetConditioning(conditioning, &m.unet.conditioning))
      throw fail("unet.conditioning = '" + conditioning +
                 "'; this build knows 'film' and 'cross_attention'");
    if (m.unet.conditioning == UnetConditioning::kCrossAttention) {
      m.unet.attention_heads = u.at("attention_heads").get<int>();
      m.unet.cond_tokens = u.at("cond_tokens").get<int>();
      m.unet.token_dim = u.at("token_dim").get<int>();
    }
    const auto& o = h.at("observation");
    m.observation.observation_steps = o.at("observation_steps").get<int>();
    m.observation.max_obstacles = o.at("max_obstacles").get<int>();
    m.observation.position_scale = o.at("position_scale").get<double>();
    m.observation.obstacle_scale = o.at("obstacle_scale").get<double>();
    // Absent in files written before the agent frame existed: those are world.
    const std::string frame = o.value("frame", std::string("world"));
    if (!ParsePolicyFrame(frame, &m.observation.frame))
      throw fail("observation.frame = '" + frame + "'; this build knows 'world', 'agent' and 'goal'");
    const auto& n = h.at("normalizer");
    m.normalizer = ActionNormalizer(n.at("min").get<std::vector<double>>(),
                                    n.at("max").get<std::vector<double>>());
    const auto& p = h.at("policy");
    if (p.at("action_space").get<std::string>() != "displacement")
      throw fail("policy.action_space is not 'displacement'");
    m.policy.action_stride = p.at("action_stride").get<int>();
    m.policy.body_fixed_sensor = p.at("body_fixed_sensor").get<bool>();
    m.policy.executed_actions = p.at("executed_actions").get<int>();
    m.policy.diffusion_steps = p.at("diffusion_steps").get<int>();
    m.policy.sampler = p.at("sampler").get<std::string>();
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
