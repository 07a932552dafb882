#pragma once

// The subcommands of the `autotour` CLI. Each one parses nothing itself: main.cc fills its
// arguments with CLI11, and the command calls one library function and prints the result.

#include <functional>
#include <string>

#include "autotour/io/read_scan.h"

namespace CLI {
class App;
}

namespace autotour::app {

// What a parsed subcommand will run; returns the process exit code.
using Runner = std::function<int()>;

// Options shared by every command that reads a scan.
struct ScanArgs {
  std::string path;
  io::ReadOptions read;
};

struct InfoArgs {
  ScanArgs scan;
  bool json = false;
};
// Adds the positional SCENE and the read options (--drop-invalid, --strict) to a subcommand.
void AddScanOptions(CLI::App* cmd, ScanArgs* args);

void AddInfoCommand(CLI::App* app, Runner* runner);

}  // namespace autotour::app
