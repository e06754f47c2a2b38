#include "cl/program.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <unistd.h>

namespace selmlt {

const std::map<std::string, std::string>& EmbeddedKernelFiles();  // generated at build time

namespace fs = std::filesystem;

namespace {

// A kernel file's text: from SELMLT_KERNEL_DIR when set (development: edit and rerun
// without rebuilding), else from the copy embedded in the binary.
bool ReadKernelFile(const std::string& name, std::string* text) {
  if (const char* dir = std::getenv("SELMLT_KERNEL_DIR")) {
    fs::path p = fs::path(dir) / name;
    if (name.rfind("selmlt/", 0) == 0) p = fs::path(dir) / ".." / "include" / name;
    std::ifstream f(p);
    if (f) {
      std::stringstream ss;
      ss << f.rdbuf();
      *text = ss.str();
      return true;
    }
  }
  auto& files = EmbeddedKernelFiles();
  auto it = files.find(name);
  if (it == files.end()) return false;
  *text = it->second;
  return true;
}

void Expand(const std::string& name, std::set<std::string>& seen, std::string& out) {
  if (!seen.insert(name).second) return;
  std::string text;
  if (!ReadKernelFile(name, &text)) throw DeviceError("kernel source '" + name + "' not found");
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  out += "#line 1 \"" + name + "\"\n";
  while (std::getline(in, line)) {
    ++lineno;
    size_t p = line.find_first_not_of(" \t");
    if (p != std::string::npos && line.compare(p, 8, "#include") == 0) {
      size_t a = line.find('"', p), b = a == std::string::npos ? a : line.find('"', a + 1);
      if (a != std::string::npos && b != std::string::npos) {
        Expand(line.substr(a + 1, b - a - 1), seen, out);
        out += "#line " + std::to_string(lineno + 1) + " \"" + name + "\"\n";
        continue;
      }
    }
    out += line;
    out += '\n';
  }
}

uint64_t Fnv1a(const std::string& s, uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

std::string Hex(uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", (unsigned long long)v);
  return buf;
}

// The build log's first line that reads like an error.
std::string FirstError(const std::string& log) {
  std::istringstream in(log);
  std::string line, first;
  while (std::getline(in, line)) {
    if (first.empty() && !line.empty()) first = line;
    if (line.find("error") != std::string::npos) return line;
  }
  return first.empty() ? "(empty build log)" : first;
}

bool WriteFileAtomic(const fs::path& path, const void* data, size_t size) {
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  fs::path tmp = path;
  // Per process and thread: the devices of a job build in threads of one process.
  tmp += ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(std::hash<std::thread::id>()(std::this_thread::get_id()));
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) return false;
    f.write(static_cast<const char*>(data), std::streamsize(size));
    if (!f) return false;
  }
  fs::rename(tmp, path, ec);
  if (ec) fs::remove(tmp, ec);
  return !ec;
}

}  // namespace

std::string AssembleKernelSource(const std::string& main_file) {
  std::set<std::string> seen;
  std::string out;
  Expand(main_file, seen, out);
  return out;
}

std::string ProgramCacheDir() {
  if (const char* d = std::getenv("SELMLT_CACHE_DIR")) return d;
  if (const char* x = std::getenv("XDG_CACHE_HOME")) return (fs::path(x) / "selmlt").string();
  if (const char* h = std::getenv("HOME")) return (fs::path(h) / ".cache" / "selmlt").string();
  return (fs::temp_directory_path() / "selmlt-cache").string();
}

cl::Program BuildProgram(DeviceContext& dc, const std::string& main_file, const std::string& options,
                         ProgramBuildStats* stats) {
  auto t0 = std::chrono::steady_clock::now();
  std::string source = AssembleKernelSource(main_file);
  const DeviceInfo& di = dc.info;
  std::string key_text = di.platform_name + "\n" + di.platform_version + "\n" + di.name + "\n" + di.version + "\n" +
                         di.driver_version + "\n" + options + "\n" + source;
  std::string key = Hex(Fnv1a(key_text));
  // One build at a time in a process: the devices of a job (threads) that share a device
  // kind then find the first one's program in the cache instead of compiling it again.
  static std::mutex build_mutex;
  std::lock_guard<std::mutex> lock(build_mutex);
  fs::path base = fs::path(main_file).stem();
  fs::path cache_file = fs::path(ProgramCacheDir()) / (base.string() + "-" + key + ".bin");
  ProgramBuildStats local;
  local.cache_file = cache_file.string();

  // Cached binary first; any failure to load it falls back to a source build.
  {
    std::ifstream f(cache_file, std::ios::binary);
    if (f) {
      std::vector<unsigned char> bin((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
      try {
        cl::Program::Binaries bins{bin};
        std::vector<cl::Device> devs{di.device};
        cl::Program prog(dc.context, devs, bins);
        prog.build(devs, options.c_str());
        local.from_cache = true;
        local.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (stats) *stats = local;
        return prog;
      } catch (const cl::Error&) {
        std::error_code ec;
        fs::remove(cache_file, ec);
      }
    }
  }

  cl::Program prog(dc.context, source);
  try {
    prog.build(std::vector<cl::Device>{di.device}, options.c_str());
  } catch (const cl::Error& e) {
    std::string log;
    try {
      log = prog.getBuildInfo<CL_PROGRAM_BUILD_LOG>(di.device);
    } catch (const cl::Error&) {
    }
    fs::path log_file = fs::temp_directory_path() / (base.string() + "-" + key + "-build.log");
    std::string full = "options: " + options + "\n\n" + log + "\n\n---- source ----\n" + source;
    WriteFileAtomic(log_file, full.data(), full.size());
    throw DeviceError("building kernel program '" + main_file + "' for " + di.name + " failed: " + FirstError(log) +
                      " (full log: " + log_file.string() + ")");
  }
  try {
    auto bins = prog.getInfo<CL_PROGRAM_BINARIES>();
    if (!bins.empty() && !bins[0].empty()) WriteFileAtomic(cache_file, bins[0].data(), bins[0].size());
  } catch (const cl::Error&) {
    // A device that cannot return binaries just builds every time.
  }
  local.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (stats) *stats = local;
  return prog;
}

}  // namespace selmlt
