// The dataset folder format, readable with pandas (`pd.read_csv(dir + "/trajectories.csv")`).
//
//   DIR/meta.json         {"format": "glimpse-dataset", "version": 1, "scenario", "seed",
//                          "h", "max_steps", "dynamics", "observation_space", "policy",
//                          "truth": {name: value}, "noise": {"sigma": [3], "lapse",
//                          "lapse_lower": [3], "lapse_upper": [3]},
//                          "world": {"bounds": [xmin, ymin, xmax, ymax],
//                                    "start": [x, y, phi, psi], "goal": [x, y],
//                                    "goal_tolerance"}, "trajectories": N}
//   DIR/trajectories.csv  trajectory,step,x,y,phi,psi     (states x_0..x_T, in order)
//   DIR/obstacles.csv     trajectory,obstacle,motion,x,y,radius,vx,vy,frame_dt
//                         motion: static | constant_velocity (bounces inside the world
//                         bounds) | replayed (centres in tracks.csv)
//   DIR/tracks.csv        trajectory,obstacle,frame,x,y    (only with replayed obstacles)
// Numbers are written with 17 significant digits so actions recovered from states are
// exact to round-off.
//
// Reading validates everything and throws DatasetError with a one-line message naming
// the file, the line and the field. Writing goes to a temporary folder that is renamed
// into place, so a failure never leaves a half-written dataset; an existing folder is
// replaced only when `overwrite` is set and it holds a glimpse dataset.
#pragma once

#include <stdexcept>
#include <string>

#include "models/dataset.h"

namespace glimpse {

class DatasetError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

Dataset ReadDataset(const std::string& dir);

// Writes the folder atomically; an existing folder is replaced only with overwrite and
// only if it is a dataset (holds meta.json). Refuses, before writing anything, a
// dataset with a non-finite state (ReadDataset would refuse it).
void WriteDataset(const Dataset& dataset, const std::string& dir, bool overwrite = false);

// What WriteDataset would refuse about the place, checked before the work that makes the
// dataset: a missing parent folder, an existing `dir` without overwrite, an existing
// folder that is not a dataset. Throws std::runtime_error naming the folder.
void CheckDatasetOutput(const std::string& dir, bool overwrite);

// What a dataset folder holds, wherever it lies: a JSON object giving each of its files
// (tracks.csv only where it exists) its size and CRC-32, without parsing them. For
// records that must tell one dataset from another without loading it: a training
// checkpoint refuses to go on from other data. Throws DatasetError naming the folder or
// the file it cannot read.
std::string DescribeDatasetFiles(const std::string& dir);

}  // namespace glimpse
