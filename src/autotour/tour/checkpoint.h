#pragma once

// state.json: the checkpoint of a running tour, from which `autotour explore --resume DIR`
// continues it (docs/outputs.md). The recorder rewrites it atomically (temporary file, rename)
// after every step, once that step's lines are in the line files, so at any moment it describes
// a step count the line files have reached; lines beyond it come from a step whose state was not
// saved and are dropped on resume.
//
// Every double is written as a C99 hexadecimal float ("0x1.91eb851eb851fp+1"), which reads back
// to the same bits: the resumed tour computes exactly what the uninterrupted one would have, and
// its trajectory.tum is byte-identical.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "autotour/control/explorer.h"
#include "autotour/tour/output_dir.h"
#include "autotour/tour/summary.h"

namespace autotour::tour {

// The pose of one recent step, exactly (frames lost at a kill are re-rendered from these).
struct RecentPose {
  int step = 0;
  Rigid3 cam_from_world;
};

struct Checkpoint {
  control::ExplorerState explorer;  // the state step explorer.next_step starts from
  TourStatistics statistics;        // of steps 0 .. next_step - 1
  std::vector<RecentPose> recent;   // the last kRecentPoses steps' poses, oldest first
  double control_seconds = 0.0;     // loop time of the earlier sessions and this one so far
  double record_seconds = 0.0;
  int sessions = 1;          // 1 + the number of resumes
  std::string options_hash;  // OptionsHash of summary.json's "options"
  nlohmann::json scene;      // path, bytes, points: what the tour was started on
};

// How many recent poses a checkpoint keeps: more than the frame writer's queue (8) plus the frame
// being written, the frames a kill can lose.
inline constexpr int kRecentPoses = 16;

// FNV-1a 64 of the compact dump of `options`, as 16 hex digits (the check that a resume uses the
// options its tour started with).
std::string OptionsHash(const nlohmann::json& options);

// A double as a hexadecimal float string, and back (InputError(what, where) when not a number).
std::string HexDouble(double v);
double ParseHexDouble(const nlohmann::json& j, const std::string& where);

nlohmann::json CheckpointToJson(const Checkpoint& checkpoint);
// Throws InputError(what, where) when a key is missing or has the wrong type.
Checkpoint CheckpointFromJson(const nlohmann::json& json, const std::string& where);

// Reads DIR/state.json. Throws InputError(what, path).
Checkpoint ReadCheckpoint(const std::string& path);

}  // namespace autotour::tour
