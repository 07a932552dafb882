#include "autotour/tour/video.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <poll.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "autotour/core/error.h"
#include "autotour/tour/output_dir.h"

extern char** environ;

namespace autotour::tour {
namespace fs = std::filesystem;
namespace {

// The last non-empty line of a text.
std::string LastLine(const std::string& text) {
  std::size_t end = text.find_last_not_of("\r\n \t");
  if (end == std::string::npos) return {};
  const std::size_t begin = text.find_last_of('\n', end);
  return text.substr(begin == std::string::npos ? 0 : begin + 1,
                     end + 1 - (begin == std::string::npos ? 0 : begin + 1));
}

// Closes a pipe's two ends.
void ClosePipe(int fds[2]) {
  for (int i = 0; i < 2; ++i) {
    if (fds[i] >= 0) ::close(fds[i]);
    fds[i] = -1;
  }
}

}  // namespace

std::optional<std::string> FindProgram(const std::string& name) {
  if (name.find('/') != std::string::npos) {
    if (::access(name.c_str(), X_OK) == 0) return name;
    return std::nullopt;
  }
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/local/bin:/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= dirs.size()) {
    std::size_t colon = dirs.find(':', start);
    if (colon == std::string::npos) colon = dirs.size();
    const std::string dir = colon > start ? dirs.substr(start, colon - start) : ".";
    const std::string candidate = dir + "/" + name;
    std::error_code ec;
    if (::access(candidate.c_str(), X_OK) == 0 && fs::is_regular_file(candidate, ec)) {
      return candidate;
    }
    start = colon + 1;
  }
  return std::nullopt;
}

ProgramResult RunProgram(const std::vector<std::string>& argv) {
  AT_CHECK(!argv.empty());
  const std::optional<std::string> program = FindProgram(argv[0]);
  if (!program) throw InputError("program not found on PATH", argv[0]);
  int out_pipe[2] = {-1, -1}, err_pipe[2] = {-1, -1};
  if (::pipe2(out_pipe, O_CLOEXEC) != 0 || ::pipe2(err_pipe, O_CLOEXEC) != 0) {
    ClosePipe(out_pipe);
    ClosePipe(err_pipe);
    throw InputError(std::string("cannot create a pipe: ") + std::strerror(errno), argv[0]);
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&actions, err_pipe[1], 2);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int spawn_error =
      posix_spawn(&pid, program->c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  if (spawn_error != 0) {
    ::close(out_pipe[0]);
    ::close(err_pipe[0]);
    throw InputError(std::string("cannot start: ") + std::strerror(spawn_error), *program);
  }
  // Read both pipes until both close (poll, so that neither fills up and blocks the child).
  ProgramResult result;
  std::string err;
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  int open_fds = 2;
  char buffer[4096];
  while (open_fds > 0) {
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (pollfd& f : fds) {
      if (f.fd < 0 || (f.revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      const ssize_t n = ::read(f.fd, buffer, sizeof(buffer));
      if (n > 0) {
        std::string& sink = (&f == &fds[0]) ? result.output : err;
        sink.append(buffer, static_cast<std::size_t>(n));
        if (sink.size() > (1u << 20)) sink.erase(0, sink.size() - (1u << 19));  // keep the tail
      } else if (n == 0 || errno != EINTR) {
        ::close(f.fd);
        f.fd = -1;
        --open_fds;
      }
    }
  }
  for (pollfd& f : fds) {
    if (f.fd >= 0) ::close(f.fd);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.error_tail = LastLine(err);
  return result;
}

void EncodeVideo(const std::string& frames_dir, int first_number, const std::string& output,
                 const VideoOptions& options) {
  if (!FindProgram("ffmpeg")) {
    throw InputError(
        "ffmpeg not found on PATH, needed for the video (install the Debian package "
        "ffmpeg: scripts/install_deps.sh)",
        "--video");
  }
  const std::string tmp = output + ".tmp";
  const std::string fps = fmt::format("{}", options.fps);
  const ProgramResult r = RunProgram({"ffmpeg",
                                      "-nostdin",
                                      "-hide_banner",
                                      "-loglevel",
                                      "error",
                                      "-y",
                                      "-framerate",
                                      fps,
                                      "-start_number",
                                      std::to_string(first_number),
                                      "-i",
                                      frames_dir + "/%06d.png",
                                      "-vf",
                                      "pad=ceil(iw/2)*2:ceil(ih/2)*2:color=white",
                                      "-c:v",
                                      "libx264",
                                      "-preset",
                                      options.preset,
                                      "-crf",
                                      std::to_string(options.crf),
                                      "-pix_fmt",
                                      "yuv420p",
                                      "-r",
                                      fps,
                                      "-movflags",
                                      "+faststart",
                                      "-f",
                                      "mp4",
                                      tmp});
  if (r.exit_code != 0) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(fmt::format("ffmpeg failed (exit {}): {}", r.exit_code,
                                 r.error_tail.empty() ? "no message" : r.error_tail),
                     output);
  }
  RenameDurably(tmp, output);
}

std::optional<int> CountVideoFrames(const std::string& path) {
  if (!FindProgram("ffprobe")) return std::nullopt;
  const ProgramResult r =
      RunProgram({"ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                  "-show_entries", "stream=nb_read_frames", "-of", "csv=p=0", path});
  if (r.exit_code != 0) return std::nullopt;
  try {
    return std::stoi(r.output);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

}  // namespace autotour::tour
