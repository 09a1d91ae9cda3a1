#include "models/dataset_io.h"

#include <boost/crc.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>
#include <vector>

#include "models/action_noise.h"
#include "models/atomic_output.h"
#include "models/csv_reader.h"
#include "models/error_text.h"
#include "models/strict_json.h"

namespace glimpse {
namespace fs = std::filesystem;
using nlohmann::json;
using internal::CsvReader;

namespace {

constexpr int kFormatVersion = 1;
// How far outside the world's bounds, in world diagonals, a recorded position may lie.
// Agents and replayed obstacles may leave the world; a point a million diagonals out is
// a corrupt file, and squared distances to it would overflow.
constexpr double kMaxDiagonalsOutside = 1e6;

bool FarOutside(const Box& bounds, const Vec2& p) {
  const double margin = kMaxDiagonalsOutside * bounds.diagonal();
  return !(p.x() >= bounds.min.x() - margin && p.x() <= bounds.max.x() + margin &&
           p.y() >= bounds.min.y() - margin && p.y() <= bounds.max.y() + margin);
}

// Typed access to meta.json with messages naming the field.
class Meta {
 public:
  Meta(const std::string& path, const json& j) : path_(path), j_(j) {}

  const json& At(const std::string& dotted) const {
    const json* node = &j_;
    std::string rest = dotted;
    while (true) {
      const size_t dot = rest.find('.');
      const std::string key = rest.substr(0, dot);
      if (!node->is_object() || !node->contains(key)) Fail(dotted, "is missing");
      node = &(*node)[key];
      if (dot == std::string::npos) return *node;
      rest = rest.substr(dot + 1);
    }
  }
  double Number(const std::string& field) const {
    const json& v = At(field);
    if (!v.is_number()) Fail(field, "is not a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) Fail(field, "is not finite");
    return x;
  }
  std::string Text(const std::string& field) const {
    const json& v = At(field);
    if (!v.is_string()) Fail(field, "is not a string");
    return v.get<std::string>();
  }
  std::vector<double> Numbers(const std::string& field, size_t n) const {
    const json& v = At(field);
    if (!v.is_array() || v.size() != n)
      Fail(field, "must be an array of " + std::to_string(n) + " numbers");
    std::vector<double> out;
    for (const json& e : v) {
      if (!e.is_number() || !std::isfinite(e.get<double>()))
        Fail(field, "must hold finite numbers only");
      out.push_back(e.get<double>());
    }
    return out;
  }
  [[noreturn]] void Fail(const std::string& field, const std::string& message) const {
    throw DatasetError(path_ + ": field '" + field + "' " + message);
  }

 private:
  std::string path_;
  const json& j_;
};

DatasetInfo ReadMeta(const std::string& path, World* world_template, size_t* count) {
  if (fs::is_directory(path)) throw DatasetError(path + ": is a folder, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DatasetError(path + ": cannot open file (is this a glimpse dataset folder?)");
  std::ostringstream text;
  text << in.rdbuf();
  json j;
  try {
    j = ParseStrictJson(text.str());
  } catch (const std::invalid_argument& e) {
    throw DatasetError(path + ": malformed JSON: " + std::string(e.what()));
  }
  const Meta meta(path, j);
  if (meta.Text("format") != "glimpse-dataset")
    meta.Fail("format", "must be 'glimpse-dataset'");
  if (meta.Number("version") != kFormatVersion)
    meta.Fail("version", "is " + meta.At("version").dump() + "; this build reads version " +
                             std::to_string(kFormatVersion));
  DatasetInfo info;
  info.scenario = meta.Text("scenario");
  const json& seed = meta.At("seed");
  if (!seed.is_number_unsigned()) meta.Fail("seed", "must be a non-negative integer");
  info.seed = seed.get<uint64_t>();
  info.h = meta.Number("h");
  // Outside this range the actions recovered from a step (displacement / h) overflow
  // or vanish, and every likelihood is -inf without an error.
  if (!(info.h >= 1e-6 && info.h <= 1e6)) meta.Fail("h", "must be in [1e-6, 1e6]");
  const double max_steps = meta.Number("max_steps");
  if (!(max_steps >= 1.0 && max_steps <= 1e9) || max_steps != std::floor(max_steps))
    meta.Fail("max_steps", "must be an integer in [1, 1e9]");
  info.max_steps = static_cast<int>(max_steps);
  info.dynamics = meta.Text("dynamics");
  info.observation_space = meta.Text("observation_space");
  info.policy = meta.Text("policy");
  const json& truth = meta.At("truth");
  if (!truth.is_object()) meta.Fail("truth", "must be an object");
  for (const auto& [name, value] : truth.items()) info.truth[name] = meta.Number("truth." + name);

  const auto bounds = meta.Numbers("world.bounds", 4);
  const auto start = meta.Numbers("world.start", 4);
  const auto goal = meta.Numbers("world.goal", 2);
  if (!(bounds[0] < bounds[2] && bounds[1] < bounds[3]))
    meta.Fail("world.bounds", "must be [min_x, min_y, max_x, max_y] with min < max");
  world_template->bounds = Box{Vec2(bounds[0], bounds[1]), Vec2(bounds[2], bounds[3])};
  world_template->start.position = Vec2(start[0], start[1]);
  world_template->start.phi = start[2];
  world_template->start.psi = start[3];
  world_template->goal = Vec2(goal[0], goal[1]);
  world_template->goal_tolerance = meta.Number("world.goal_tolerance");
  const double diagonal = world_template->bounds.diagonal();
  if (!(world_template->goal_tolerance >= 0.0 && world_template->goal_tolerance <= diagonal))
    meta.Fail("world.goal_tolerance", "must be in [0, the world's diagonal " +
                                          ShownNumber(diagonal) + "]");

  const auto sigma = meta.Numbers("noise.sigma", 3);
  const auto lo = meta.Numbers("noise.lapse_lower", 3);
  const auto hi = meta.Numbers("noise.lapse_upper", 3);
  const auto max_sigma = MaxRecordedSigma(diagonal, info.h);
  for (int k = 0; k < 3; ++k) {
    if (!(sigma[k] == 0.0 || (sigma[k] >= kMinRecordedSigma && sigma[k] <= max_sigma[k])))
      meta.Fail("noise.sigma", "entry " + std::to_string(k) + " is " + ShownNumber(sigma[k]) +
                                   "; must be 0 or in [" + ShownNumber(kMinRecordedSigma) +
                                   ", " + ShownNumber(max_sigma[k]) + "] (as simulate allows)");
    info.noise.sigma[k] = sigma[k];
    info.noise.lapse_lower[k] = lo[k];
    info.noise.lapse_upper[k] = hi[k];
  }
  info.noise.lapse = meta.Number("noise.lapse");
  if (!(info.noise.lapse >= 0.0 && info.noise.lapse < 1.0))
    meta.Fail("noise.lapse", "must be in [0, 1)");
  // The lapse term is uniform on its box: an empty box has no density.
  for (int k = 0; k < 3 && info.noise.lapse > 0.0; ++k)
    if (!(hi[k] > lo[k]))
      meta.Fail("noise.lapse_upper", "entry " + std::to_string(k) +
                                         " must exceed noise.lapse_lower's when noise.lapse > 0");
  const double n = meta.Number("trajectories");
  if (!(n >= 1.0) || n != std::floor(n)) meta.Fail("trajectories", "must be a positive integer");
  // Every trajectory has rows in trajectories.csv, each at least "0,0,0,0,0,0\n": a count
  // the file has no room for is refused here, before it is allocated.
  std::error_code ec;
  const auto states_bytes =
      fs::file_size(fs::path(path).parent_path() / "trajectories.csv", ec);
  if (!ec && n > static_cast<double>(states_bytes) / 12.0)
    meta.Fail("trajectories", "is " + meta.At("trajectories").dump() +
                                  ", more than trajectories.csv (" +
                                  std::to_string(states_bytes) + " bytes) can hold");
  *count = static_cast<size_t>(n);
  return info;
}

void ReadStates(const std::string& path, Dataset* data) {
  CsvReader csv(path, {"trajectory", "step", "x", "y", "phi", "psi"});
  const long n = static_cast<long>(data->trajectories.size());
  long current = -1;
  while (csv.Next()) {
    const long t = csv.Integer(0);
    if (t < 0 || t >= n) csv.Fail(0, std::to_string(t) + " is outside [0, " + std::to_string(n) + ")");
    if (t < current) csv.Fail(0, "trajectories must appear in order");
    current = t;
    auto& states = data->trajectories[t].states;
    if (csv.Integer(1) != static_cast<long>(states.size()))
      csv.Fail(1, "expected step " + std::to_string(states.size()));
    if (static_cast<long>(states.size()) > data->info.max_steps)
      csv.Fail(1, "trajectory " + std::to_string(t) + " is longer than meta.json's max_steps (" +
                      std::to_string(data->info.max_steps) + ")");
    AgentState s;
    s.position = Vec2(csv.Number(2), csv.Number(3));
    if (FarOutside(data->trajectories[t].world.bounds, s.position))
      csv.Fail(2, "the position lies more than a million world diagonals outside world.bounds");
    s.phi = csv.Number(4);
    s.psi = csv.Number(5);
    if (states.empty()) {
      // Evaluation regenerates each trajectory from the world's start: one that began
      // elsewhere would be compared with a path it never took.
      const AgentState& start = data->trajectories[t].world.start;
      const double tolerance = 1e-6 * (1.0 + start.position.norm());
      if ((s.position - start.position).norm() > tolerance ||
          std::abs(WrapAngle(s.phi - start.phi)) > 1e-6 ||
          std::abs(WrapAngle(s.psi - start.psi)) > 1e-6)
        csv.FailRow("trajectory " + std::to_string(t) +
                    " does not start at meta.json's world.start");
    }
    states.push_back(s);
  }
  for (size_t t = 0; t < data->trajectories.size(); ++t)
    if (data->trajectories[t].states.size() < 2)
      throw DatasetError(path + ": trajectory " + std::to_string(t) + " has " +
                         std::to_string(data->trajectories[t].states.size()) +
                         " states; needs at least 2 (one action)");
}

void ReadObstacles(const std::string& dir, Dataset* data) {
  const std::string path = dir + "/obstacles.csv";
  CsvReader csv(path, {"trajectory", "obstacle", "motion", "x", "y", "radius", "vx", "vy",
                       "frame_dt"});
  const long n = static_cast<long>(data->trajectories.size());
  std::vector<std::pair<long, long>> replayed;
  while (csv.Next()) {
    const long t = csv.Integer(0);
    if (t < 0 || t >= n) csv.Fail(0, std::to_string(t) + " is outside [0, " + std::to_string(n) + ")");
    World& w = data->trajectories[t].world;
    if (csv.Integer(1) != static_cast<long>(w.obstacles.size()))
      csv.Fail(1, "expected obstacle " + std::to_string(w.obstacles.size()));
    const Vec2 c(csv.Number(3), csv.Number(4));
    if (FarOutside(w.bounds, c))
      csv.Fail(3, "the centre lies more than a million world diagonals outside world.bounds");
    const double radius = csv.Number(5);
    if (!(radius >= 0.0 && radius <= w.bounds.diagonal()))
      csv.Fail(5, "must be in [0, the world's diagonal]");
    // Every column is a number in every row, even where the motion ignores it: a
    // letter in one is a damaged file, not a default.
    for (size_t i : {6, 7, 8}) csv.Number(i);
    const std::string_view motion = csv.Text(2);
    if (motion == "static") {
      w.obstacles.push_back(Obstacle::Static(c, radius));
    } else if (motion == "constant_velocity") {
      // It bounces inside the world's bounds: a start outside them would be folded
      // back in, somewhere other than where the file says it was.
      if (!(c.x() >= w.bounds.min.x() && c.x() <= w.bounds.max.x() &&
            c.y() >= w.bounds.min.y() && c.y() <= w.bounds.max.y()))
        csv.Fail(3, "a bouncing obstacle must start inside world.bounds");
      w.obstacles.push_back(
          Obstacle::ConstantVelocity(c, Vec2(csv.Number(6), csv.Number(7)), radius, w.bounds));
    } else if (motion == "replayed") {
      const double dt = csv.Number(8);
      if (!(dt > 0.0)) csv.Fail(8, "must be > 0");
      w.obstacles.push_back(Obstacle::Replayed({c}, dt, radius));  // track filled below
      replayed.emplace_back(t, static_cast<long>(w.obstacles.size() - 1));
    } else {
      csv.Fail(2, internal::Quoted(motion) + "; expected static, constant_velocity or replayed");
    }
  }
  const std::string tracks_path = dir + "/tracks.csv";
  // A track for an obstacle obstacles.csv does not replay would be silently ignored:
  // the two files disagree about the world.
  auto stray = [&](long t, long k) {
    return DatasetError(tracks_path + ": a track for trajectory " + std::to_string(t) +
                        " obstacle " + std::to_string(k) +
                        ", which obstacles.csv does not list as replayed");
  };
  if (replayed.empty()) {
    if (fs::exists(tracks_path)) {
      CsvReader tracks(tracks_path, {"trajectory", "obstacle", "frame", "x", "y"});
      if (tracks.Next()) throw stray(tracks.Integer(0), tracks.Integer(1));
    }
    return;
  }
  CsvReader tracks(tracks_path, {"trajectory", "obstacle", "frame", "x", "y"});
  std::map<std::pair<long, long>, std::vector<Vec2>> centres;
  while (tracks.Next()) {
    auto& track = centres[{tracks.Integer(0), tracks.Integer(1)}];
    if (tracks.Integer(2) != static_cast<long>(track.size()))
      tracks.Fail(2, "expected frame " + std::to_string(track.size()));
    track.emplace_back(tracks.Number(3), tracks.Number(4));
    const long t = tracks.Integer(0);
    if (t >= 0 && t < static_cast<long>(data->trajectories.size()) &&
        FarOutside(data->trajectories[t].world.bounds, track.back()))
      tracks.Fail(3, "the centre lies more than a million world diagonals outside world.bounds");
  }
  for (const auto& [t, k] : replayed) {
    auto it = centres.find({t, k});
    if (it == centres.end())
      throw DatasetError(tracks_path + ": no track for trajectory " + std::to_string(t) +
                         " obstacle " + std::to_string(k));
    Obstacle& o = data->trajectories[t].world.obstacles[k];
    o = Obstacle::Replayed(std::move(it->second), o.frame_dt(), o.radius());
    centres.erase(it);
  }
  if (!centres.empty()) throw stray(centres.begin()->first.first, centres.begin()->first.second);
}

void Append(std::string* out, const char* fmt, auto... args) {
  char buffer[256];
  const int n = std::snprintf(buffer, sizeof buffer, fmt, args...);
  out->append(buffer, static_cast<size_t>(n));
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.flush();
  if (!out) throw std::runtime_error(path + ": cannot write");
}

const char* MotionName(Obstacle::Motion m) {
  switch (m) {
    case Obstacle::Motion::kStatic: return "static";
    case Obstacle::Motion::kConstantVelocity: return "constant_velocity";
    case Obstacle::Motion::kReplayed: return "replayed";
  }
  return "static";
}

}  // namespace

Dataset ReadDataset(const std::string& dir) {
  if (!fs::is_directory(dir)) throw DatasetError(dir + ": no such dataset folder");
  Dataset data;
  World world_template;
  size_t count = 0;
  data.info = ReadMeta(dir + "/meta.json", &world_template, &count);
  data.trajectories.resize(count);
  for (Trajectory& t : data.trajectories) t.world = world_template;
  ReadStates(dir + "/trajectories.csv", &data);
  ReadObstacles(dir, &data);
  return data;
}

std::string DescribeDatasetFiles(const std::string& dir) {
  if (!fs::is_directory(dir)) throw DatasetError(dir + ": no such dataset folder");
  json files = json::object();
  std::vector<char> buffer(1 << 20);
  for (const char* name : {"meta.json", "trajectories.csv", "obstacles.csv", "tracks.csv"}) {
    const std::string path = (fs::path(dir) / name).string();
    if (std::string_view(name) == "tracks.csv" && !fs::exists(path)) continue;
    std::ifstream in(path, std::ios::binary);
    if (!in) throw DatasetError(path + ": cannot open");
    boost::crc_32_type crc;
    uint64_t bytes = 0;
    while (in.read(buffer.data(), buffer.size()) || in.gcount() > 0) {
      crc.process_bytes(buffer.data(), in.gcount());
      bytes += in.gcount();
    }
    if (in.bad()) throw DatasetError(path + ": read error");
    char hex[9];
    std::snprintf(hex, sizeof hex, "%08x", crc.checksum());
    files[name] = {{"bytes", bytes}, {"crc32", hex}};
  }
  return files.dump();
}

namespace {
// A folder --force may replace: a glimpse dataset (its meta.json says so) holding
// nothing but a dataset's own files, so that no file of the user's goes with it.
bool IsDatasetFolder(const std::string& dir) {
  try {
    std::ifstream in(dir + "/meta.json");
    if (!in) return false;
    const json meta = json::parse(in);
    if (!meta.is_object() || meta.value("format", "") != "glimpse-dataset") return false;
    for (const auto& entry : fs::directory_iterator(dir)) {
      const std::string name = entry.path().filename().string();
      if (name != "meta.json" && name != "trajectories.csv" && name != "obstacles.csv" &&
          name != "tracks.csv")
        return false;
    }
    return true;
  } catch (const std::exception&) {
    return false;
  }
}
}  // namespace

void CheckDatasetOutput(const std::string& dir, bool overwrite) {
  CheckFolderOutput(dir, overwrite, IsDatasetFolder);
}

void WriteDataset(const Dataset& data, const std::string& dir, bool overwrite) {
  if (data.trajectories.empty()) throw std::invalid_argument("WriteDataset: no trajectories");
  // A state that overflowed (a simulation driven by absurd noise, say) is refused here,
  // rather than written into a folder that ReadDataset would refuse.
  for (size_t t = 0; t < data.trajectories.size(); ++t) {
    const Trajectory& traj = data.trajectories[t];
    for (size_t k = 0; k < traj.states.size(); ++k) {
      const AgentState& s = traj.states[k];
      if (!(std::isfinite(s.position.x()) && std::isfinite(s.position.y()) &&
            std::isfinite(s.phi) && std::isfinite(s.psi)))
        throw DatasetError(dir + ": trajectory " + std::to_string(t) + " step " +
                           std::to_string(k) + " has a non-finite state; not written");
    }
  }
  const World& w = data.trajectories.front().world;
  json meta = {
      {"format", "glimpse-dataset"},
      {"version", kFormatVersion},
      {"scenario", data.info.scenario},
      {"seed", data.info.seed},
      {"h", data.info.h},
      {"max_steps", data.info.max_steps},
      {"dynamics", data.info.dynamics},
      {"observation_space", data.info.observation_space},
      {"policy", data.info.policy},
      {"truth", data.info.truth},
      {"noise",
       {{"sigma", data.info.noise.sigma},
        {"lapse", data.info.noise.lapse},
        {"lapse_lower", data.info.noise.lapse_lower},
        {"lapse_upper", data.info.noise.lapse_upper}}},
      {"world",
       {{"bounds", {w.bounds.min.x(), w.bounds.min.y(), w.bounds.max.x(), w.bounds.max.y()}},
        {"start", {w.start.position.x(), w.start.position.y(), w.start.phi, w.start.psi}},
        {"goal", {w.goal.x(), w.goal.y()}},
        {"goal_tolerance", w.goal_tolerance}}},
      {"trajectories", data.trajectories.size()},
  };
  std::string states = "trajectory,step,x,y,phi,psi\n";
  std::string obstacles = "trajectory,obstacle,motion,x,y,radius,vx,vy,frame_dt\n";
  std::string tracks = "trajectory,obstacle,frame,x,y\n";
  bool any_replayed = false;
  states.reserve(data.num_steps() * 80);
  for (size_t t = 0; t < data.trajectories.size(); ++t) {
    const Trajectory& traj = data.trajectories[t];
    for (size_t k = 0; k < traj.states.size(); ++k) {
      const AgentState& s = traj.states[k];
      Append(&states, "%zu,%zu,%.17g,%.17g,%.17g,%.17g\n", t, k, s.position.x(),
             s.position.y(), s.phi, s.psi);
    }
    for (size_t k = 0; k < traj.world.obstacles.size(); ++k) {
      const Obstacle& o = traj.world.obstacles[k];
      Append(&obstacles, "%zu,%zu,%s,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", t, k,
             MotionName(o.motion()), o.initial_centre().x(), o.initial_centre().y(),
             o.radius(), o.velocity().x(), o.velocity().y(), o.frame_dt());
      if (o.motion() == Obstacle::Motion::kReplayed) {
        any_replayed = true;
        for (size_t f = 0; f < o.track().size(); ++f)
          Append(&tracks, "%zu,%zu,%zu,%.17g,%.17g\n", t, k, f, o.track()[f].x(),
                 o.track()[f].y());
      }
    }
  }
  WriteFolderAtomically(
      dir, overwrite, IsDatasetFolder,
      [&](const std::string& tmp) {
        WriteText(tmp + "/meta.json", meta.dump(2) + "\n");
        WriteText(tmp + "/trajectories.csv", states);
        WriteText(tmp + "/obstacles.csv", obstacles);
        if (any_replayed) WriteText(tmp + "/tracks.csv", tracks);
      });
}

}  // namespace glimpse
