#include "test_support.h"

#include <OpenImageIO/imageio.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <mutex>
#include <vector>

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

CliRun RunSelmlt(const std::string& args, const std::string& env, const std::string& launcher) {
  std::string errfile = TempDir() + "/stderr.txt";
  std::string cmd = (env.empty() ? "" : env + " ") + (launcher.empty() ? "" : launcher + " ") + SelmltBinary() + " " +
                    args + " >/dev/null 2>" + errfile;
  int st = std::system(cmd.c_str());
  std::ifstream f(errfile);
  std::stringstream ss;
  ss << f.rdbuf();
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, ss.str()};
}

std::string HeaderAttribute(const std::string& path, const std::string& name) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) return "";
  std::string v = in->spec().get_string_attribute(name);
  in->close();
  return v;
}

}  // namespace selmlt::test
