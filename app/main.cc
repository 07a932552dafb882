// autotour: the command-line tool. A thin table of subcommands (COLMAP's exe/colmap.cc); each
// one maps its flags to a library call. Errors are caught here, once, and printed as one line:
//   autotour: error: <what> (<where>)       exit 2 (bad input or arguments)
//   autotour: internal error: <what>        exit 3 (a bug: a broken invariant)

#include <CLI/CLI.hpp>
#include <cstdio>
#include <new>
#include <string>

#include "app/commands.h"
#include "autotour/core/error.h"
#include "autotour/core/logging.h"

namespace autotour::app {

void AddScanOptions(CLI::App* cmd, pipeline::ScanSource* source) {
  cmd->add_option("SCENE", source->path,
                  "Point-cloud file (PLY, PCD, LAS/LAZ, COPC, E57, XYZ/TXT/PTS/CSV)")
      ->required();
  cmd->add_flag("--drop-invalid", source->read.drop_invalid,
                "Drop points with NaN/Inf coordinates instead of rejecting the file");
  cmd->add_flag("--strict", source->read.strict,
                "Reject files with header anomalies that are otherwise warnings");
  cmd->add_option("--scan", source->read.e57_scan,
                  "E57 files: read scan N alone (0-based, as `info` lists them); default: every "
                  "scan, each moved by its pose into one cloud")
      ->check(CLI::Validator(
          [](const std::string& v) -> std::string {
            return !v.empty() && v.find_first_not_of("0123456789") == std::string::npos
                       ? std::string()
                       : "a scan index is 0 or more (as `info` lists the scans), not " + v;
          },
          "N"));
}

void AddLodOptions(CLI::App* cmd, pipeline::ScanSource* source, render::LodOptions* lod) {
  cmd->add_flag("--no-lod", source->no_lod,
                "Render every point brute force instead of through the level-of-detail octree "
                "(a COPC file's own octree, or the one built and cached for other scans)");
  cmd->add_option("--cache", source->cache_dir,
                  "Directory of the LOD cache (default: beside the scan, or ~/.cache/autotour "
                  "when that is not writable; a COPC file needs none)");
  cmd->add_option("--copc-cache-mb", source->copc_cache_mb,
                  "A COPC file whose points fit in this many MiB is decoded whole when opened; a "
                  "larger one node by node as views and obstacle queries need them, keeping at "
                  "most this much resident")
      ->capture_default_str()
      ->check(CLI::Range(std::uint64_t{1}, std::uint64_t{1} << 30));
  if (lod != nullptr) {
    cmd->add_option("--point-budget", lod->point_budget,
                    "Most points drawn from the LOD octree (0: 16 per image pixel)")
        ->capture_default_str();
    cmd->add_option(
           "--lod-spacing-px", lod->min_spacing_px,
           "Refine an octree node while its point spacing projects wider than this (pixels)")
        ->capture_default_str();
  }
}

}  // namespace autotour::app

int main(int argc, char** argv) {
  using namespace autotour;
  CLI::App app{"autotour: automatic exploration of dense coloured point clouds"};
  app.name("autotour");
  app.require_subcommand(1);
  bool quiet = false, verbose = false;
  app.add_flag("-q,--quiet", quiet, "Only errors on stderr");
  app.add_flag("-v,--verbose", verbose, "Debug messages on stderr");
  app.set_version_flag("--version", "autotour 0.1.0");
  // -q / -v also after the subcommand (`autotour explore scan.ply -q`): the subcommands, created
  // after this, pass the options they do not know to the main command.
  app.fallthrough();
  app::Runner runner;
  app::AddInfoCommand(&app, &runner);
  app::AddRenderCommand(&app, &runner);
  app::AddProbeCommand(&app, &runner);
  app::AddExploreCommand(&app, &runner);
  app::AddExportCommand(&app, &runner);

  // An unknown command is named, with the real ones (CLI11 would say "A subcommand is required").
  if (argc >= 2 && argv[1][0] != '-') {
    std::string names;
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
      known = known || sub->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::fprintf(
          stderr,
          "autotour: error: unknown command '%s' (the commands: %s; run 'autotour --help')\n",
          argv[1], names.c_str());
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "autotour: error: %s (run 'autotour --help')\n", e.what());
    return 2;
  }
  SetLogLevel(quiet ? LogLevel::kQuiet : verbose ? LogLevel::kDebug : LogLevel::kInfo);
  try {
    return runner ? runner() : 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "autotour: error: %s\n", FormatInputError(e).c_str());
    return 2;
  } catch (const InternalError& e) {
    std::fprintf(stderr, "autotour: internal error: %s\n", e.what());
    return 3;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "autotour: error: out of memory\n");
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "autotour: error: %s\n", e.what());
    return 1;
  }
}
