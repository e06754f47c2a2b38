#include "test_support.h"

#include <OpenImageIO/imageio.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <mutex>
#include <vector>

#include <chrono>
#include <thread>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

namespace selmlt::test {

std::string SharedDir() {
  if (const char* env = std::getenv("SELMLT_SHARED_DIR")) return env;
  return SELMLT_SHARED_DIR;
}

std::string SourceDir() { return SELMLT_SOURCE_DIR; }

std::string SelmltBinary() { return SELMLT_BINARY; }

namespace {
struct TempDirs {
  std::vector<std::filesystem::path> dirs;
  ~TempDirs() {
    std::error_code ec;
    for (auto& d : dirs) std::filesystem::remove_all(d, ec);
  }
};
TempDirs g_temp_dirs;
std::mutex g_temp_mutex;
}  // namespace

std::string TempDir() {
  std::lock_guard<std::mutex> lock(g_temp_mutex);
  auto base = std::filesystem::temp_directory_path();
  for (int i = 0;; ++i) {
    auto p = base / ("selmlt-test-" + std::to_string(::getpid()) + "-" + std::to_string(g_temp_dirs.dirs.size()) + "-" + std::to_string(i));
    std::error_code ec;
    if (std::filesystem::create_directory(p, ec)) {
      g_temp_dirs.dirs.push_back(p);
      return p.string();
    }
  }
}

namespace {
std::string ReadFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
int ExitCode(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : -1; }
}  // namespace

CliRun RunSelmlt(const std::string& args, const std::string& env, const std::string& launcher) {
  const std::string dir = TempDir();
  std::string cmd = (env.empty() ? "" : env + " ") + (launcher.empty() ? "" : launcher + " ") + SelmltBinary() + " " +
                    args + " >" + dir + "/stdout.txt 2>" + dir + "/stderr.txt";
  int st = std::system(cmd.c_str());
  return {ExitCode(st), ReadFile(dir + "/stderr.txt"), ReadFile(dir + "/stdout.txt")};
}

BackgroundSelmlt::BackgroundSelmlt(const std::string& args, const std::string& env) : dir_(TempDir()) {
  // `exec env ...`: the child's pid is selmlt's own, so a signal reaches the renderer.
  const std::string cmd = "exec env " + env + " " + SelmltBinary() + " " + args + " >" + dir_ + "/stdout.txt 2>" +
                          dir_ + "/stderr.txt";
  pid_ = ::fork();
  if (pid_ == 0) {
    ::execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
}

BackgroundSelmlt::~BackgroundSelmlt() {
  if (pid_ > 0 && !ended_) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status_, 0);
  }
}

bool BackgroundSelmlt::WaitFor(const std::function<bool()>& event, double timeout_s) {
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    if (event()) return true;
    if (ended_ || pid_ <= 0) return false;
    if (::waitpid(pid_, &status_, WNOHANG) == pid_) {
      ended_ = true;
      return event();
    }
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

bool BackgroundSelmlt::WaitForFile(const std::string& path, double timeout_s) {
  return WaitFor([&] { return std::filesystem::exists(path); }, timeout_s);
}

bool BackgroundSelmlt::WaitForStderr(const std::string& text, double timeout_s) {
  return WaitFor([&] { return Stderr().find(text) != std::string::npos; }, timeout_s);
}

void BackgroundSelmlt::Signal(int sig) {
  if (pid_ > 0 && !ended_) ::kill(pid_, sig);
}

CliRun BackgroundSelmlt::Wait() {
  if (pid_ > 0 && !ended_) {
    ::waitpid(pid_, &status_, 0);
    ended_ = true;
  }
  return {ExitCode(status_), Stderr(), ReadFile(dir_ + "/stdout.txt")};
}

std::string BackgroundSelmlt::Stderr() const { return ReadFile(dir_ + "/stderr.txt"); }

std::string HeaderAttribute(const std::string& path, const std::string& name) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return "";
  std::string v = in->spec().get_string_attribute(name);
  in->close();
  return v;
}

}  // namespace selmlt::test
