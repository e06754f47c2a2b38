#include "checked_render.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <type_traits>
#include <vector>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include "test_support.h"

namespace selmlt::test {

namespace fs = std::filesystem;

namespace {

// ---- the run's shared folder ------------------------------------------------------------

// A process's start time (clock ticks since boot, /proc/PID/stat field 22), "" if it is gone.
std::string StartTime(long pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const size_t close = s.rfind(')');
  if (close == std::string::npos) return "";
  std::istringstream rest(s.substr(close + 2));
  std::string field;
  for (int i = 3; i <= 22 && rest >> field; ++i)
    if (i == 22) return field;
  return "";
}

// An exclusive lock on `path` (created if missing) while it lives; the kernel drops it if
// the process dies, so a crashed test never blocks the others.
class FileLock {
 public:
  explicit FileLock(const std::string& path) : fd_(::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644)) {
    if (fd_ >= 0) ::flock(fd_, LOCK_EX);
  }
  ~FileLock() {
    if (fd_ >= 0) {
      ::flock(fd_, LOCK_UN);
      ::close(fd_);
    }
  }
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

 private:
  int fd_;
};

uint64_t Fnv1a(const void* data, size_t n, uint64_t h = 1469598103934665603ull) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}
uint64_t Fnv1a(const std::string& s, uint64_t h = 1469598103934665603ull) { return Fnv1a(s.data(), s.size(), h); }
std::string Hex(uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

// ---- what identifies a render -----------------------------------------------------------

// Every file of the scene's folder, by content: a scene the stress tests generate per
// process has another path but the same files.
std::string SceneContentKey(const std::string& path) {
  std::vector<fs::path> files;
  std::error_code ec;
  const fs::path folder = fs::path(path).parent_path();
  for (auto it = fs::recursive_directory_iterator(folder, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec))
    if (it->is_regular_file()) files.push_back(it->path());
  std::sort(files.begin(), files.end());
  uint64_t h = Fnv1a(fs::path(path).filename().string());
  for (const fs::path& f : files) {
    std::ifstream in(f, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    h = Fnv1a(fs::relative(f, folder).string(), h);
    h = Fnv1a(bytes, h);
  }
  return Hex(h);
}

// The executable (its kernels are embedded in it): path, size and time.
std::string BinaryKey() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  const auto size = fs::file_size(exe, ec);
  const auto time = fs::last_write_time(exe, ec).time_since_epoch().count();
  return exe.string() + ":" + std::to_string(size) + ":" + std::to_string(time);
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

#if defined(__GLIBCXX__) && defined(__x86_64__)
static_assert(sizeof(RenderSettings) == 360,
              "RenderSettings changed: add the new setting to RenderKey (tests/support/checked_render.cpp), "
              "then this size, so that renders that differ in it are not shared");
#endif

// Every setting that shapes the image, or "" if the image is not fixed by them: a time
// budget, a stop flag or checkpoints, or passes sized by time for the methods whose image
// depends on the pass split.
std::string RenderKey(const std::string& path, int size, const RenderSettings& s, const std::string& edit_key) {
  const bool split_matters = s.method == Method::kMmlt || s.method == Method::kMis || s.method == Method::kSelective;
  if (s.time_seconds > 0 || s.stop || s.checkpoint || (split_matters && s.pass_size <= 0)) return "";
  std::ostringstream k;
  const char* device = std::getenv("SELMLT_DEVICE");
  k << "binary " << BinaryKey() << "\nscene " << SceneContentKey(path) << " " << fs::path(path).filename().string()
    << "\nedit " << edit_key << "\nsize " << size << "\ndevice " << (device ? device : "") << " [" << s.device
    << "] [" << s.devices << "]\n";
  k << "method " << MethodName(s.method) << " sampler " << SamplerName(s.sampler) << " spp " << s.spp << " max_depth " << s.max_depth << " rr_depth " << s.rr_depth
    << " seed " << s.seed << " pass_size " << s.pass_size << " pass_seconds " << Num(s.pass_seconds) << "\n";
  k << "mmlt mpp " << Num(s.mutations_per_pixel) << " chains " << s.chains << " large " << Num(s.large_step)
    << " small " << Num(s.small_step) << " light " << MmltLightName(s.mmlt_light) << " bootstrap " << s.bootstrap
    << " importance " << s.importance.size() << ":" << Hex(Fnv1a(s.importance.data(), s.importance.size() * sizeof(float)))
    << "\n";
  k << "selective omc " << OmcMethodName(s.omc) << " mask_spp " << s.mask_spp << " mask " << int(s.mask.rule) << " " << Num(s.mask.hard_variance) << " " << s.mask.median << " "
    << Num(s.mask.eps) << " " << Num(s.mask.threshold) << " " << Num(s.mask.tau) << " " << s.mask.connectivity
    << " lambertian " << s.lambertian_omc << " composite " << CompositeName(s.composite) << " share " << Num(s.mcmc_share) << " "
    << s.mcmc_share_auto << " normalisation " << MmltNormalisationName(s.mmlt_normalisation) << " everywhere "
    << Num(s.mmlt_everywhere_share) << " gate " << int(s.mmlt_gate) << " forced "
    << (std::getenv("SELMLT_DEBUG_TRIAL") ? std::getenv("SELMLT_DEBUG_TRIAL") : "") << "\noverrides";
  for (const MaskOverride& o : s.overrides) k << " [" << o.name << "]=" << o.mcmc;
  k << "\n";
  return k.str();
}

// ---- a render in a file -----------------------------------------------------------------

struct Writer {
  std::string out;
  template <class T>
  void Pod(const T& v) {
    static_assert(std::is_trivially_copyable<T>::value, "");
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void Str(const std::string& s) {
    Pod(uint64_t(s.size()));
    out += s;
  }
  template <class T>
  void Vec(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable<T>::value, "");
    Pod(uint64_t(v.size()));
    out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void Strs(const std::vector<std::string>& v) {
    Pod(uint64_t(v.size()));
    for (const std::string& s : v) Str(s);
  }
  void Img(const Image& img) {
    Pod(img.width);
    Pod(img.height);
    Pod(img.channels);
    Vec(img.data);
  }
};

struct Reader {
  const std::string& in;
  size_t at = 0;
  bool ok = true;
  template <class T>
  void Pod(T& v) {
    if (!ok || at + sizeof v > in.size()) {
      ok = false;
      return;
    }
    std::memcpy(&v, in.data() + at, sizeof v);
    at += sizeof v;
  }
  void Str(std::string& s) {
    uint64_t n = 0;
    Pod(n);
    if (!ok || at + n > in.size()) {
      ok = false;
      return;
    }
    s.assign(in.data() + at, n);
    at += n;
  }
  template <class T>
  void Vec(std::vector<T>& v) {
    uint64_t n = 0;
    Pod(n);
    if (!ok || n > (in.size() - at) / sizeof(T)) {
      ok = false;
      return;
    }
    v.resize(n);
    std::memcpy(v.data(), in.data() + at, n * sizeof(T));
    at += n * sizeof(T);
  }
  void Strs(std::vector<std::string>& v) {
    uint64_t n = 0;
    Pod(n);
    if (!ok || n > in.size()) {
      ok = false;
      return;
    }
    v.resize(n);
    for (std::string& s : v) Str(s);
  }
  void Img(Image& img) {
    Pod(img.width);
    Pod(img.height);
    Pod(img.channels);
    Vec(img.data);
    ok = ok && img.data.size() == size_t(img.width) * img.height * img.channels;
  }
};

constexpr const char* kMagic = "selmlt test render 2";

// The same field list both ways: everything a test reads from a RenderResult.
template <class IO, class R>
void Fields(IO& io, R& r) {
  io.Img(r.direct);
  io.Img(r.indirect);
  io.Img(r.indirect_omc);
  io.Img(r.indirect_mcmc);
  io.Vec(r.gbuffer);
  io.Vec(r.mask.noise);
  io.Vec(r.mask.regions);
  io.Pod(r.mask.region_count);
  io.Vec(r.mask.aggregated);
  io.Vec(r.mask.alpha);
  io.Pod(r.mask.hard_share);
  auto& st = r.stats;
  io.Pod(st.spp);
  io.Pod(st.render_seconds);
  io.Pod(st.setup_seconds);
  io.Pod(st.program_from_cache);
  io.Pod(st.program_seconds);
  io.Pod(st.paths_per_second);
  io.Pod(st.interrupted);
  io.Str(st.device);
  io.Pod(st.device_bytes);
  io.Pod(st.launches);
  io.Pod(st.longest_launch_seconds);
  io.Pod(st.bvh_nodes);
  io.Pod(st.bvh_depth);
  io.Pod(st.unreachable_pixels);
  io.Pod(st.nonfinite_film_values);
  auto& m = st.mmlt;
  for (auto* d : {&m.bootstrap_b, &m.bootstrap_b_stderr, &m.b, &m.b_stderr, &m.bootstrap_seconds,
                  &m.mutations_per_pixel, &m.mutations_per_second, &m.large_acceptance, &m.small_acceptance})
    io.Pod(*d);
  for (auto* l : {&m.b_samples, &m.chains, &m.bootstrap_paths, &m.mutations_per_chain, &m.max_rejection_run})
    io.Pod(*l);
  io.Vec(m.b_per_length);
  io.Vec(m.b_sum_per_length);
  io.Vec(m.b_sum2_per_length);
  io.Vec(m.b_count_per_length);
  io.Vec(m.chains_per_length);
  io.Pod(m.nonfinite_chain_values);
  io.Pod(m.device_bytes);
  auto& s = st.selective;
  io.Str(s.decision);
  io.Str(s.mmlt_trial);
  for (auto* d : {&s.hard_share, &s.mask_seconds, &s.omc_seconds, &s.mcmc_seconds, &s.mcmc_share, &s.trial_with_mmlt,
                  &s.trial_without_mmlt})
    io.Pod(*d);
  io.Pod(s.omc_spp);
  auto& j = st.job;
  io.Pod(j.members);
  io.Pod(j.ranks);
  io.Strs(j.devices);
  io.Vec(j.work_shares);
  io.Strs(j.failures);
  io.Pod(j.writes_outputs);
}

void WriteRender(const std::string& file, const std::string& key, const RenderResult& r) {
  Writer w;
  w.Str(kMagic);
  w.Str(key);
  Fields(w, r);
  const std::string tmp = file + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f.write(w.out.data(), std::streamsize(w.out.size()));
    if (!f) return;  // not shared: the next test renders it again
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) fs::remove(tmp, ec);
}

bool ReadRender(const std::string& file, const std::string& key, RenderResult* r) {
  std::ifstream f(file, std::ios::binary);
  if (!f) return false;
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  Reader in{bytes};
  std::string magic, stored_key;
  in.Str(magic);
  in.Str(stored_key);
  if (!in.ok || magic != kMagic || stored_key != key) return false;
  RenderResult got;
  Fields(in, got);
  if (!in.ok || in.at != bytes.size()) return false;
  *r = std::move(got);
  return true;
}

RenderResult RenderNow(const std::string& path, int size, const RenderSettings& settings, const SceneEdit& edit) {
  LoadOptions lo;
  lo.width = size;
  lo.height = size;
  Scene scene = LoadScene(path, lo);
  if (edit) edit(scene);
  return Render(scene, settings);
}

}  // namespace

std::string RunSharedDir() {
  static const std::string dir = [] {
    if (const char* env = std::getenv("SELMLT_TEST_CACHE"); env && std::string(env) == "0") return std::string();
    std::error_code ec;
    const fs::path base = fs::temp_directory_path(ec) / ("selmlt-test-runs-" + std::to_string(::getuid()));
    // A process whose parent is gone (reparented to init) has no run to share with.
    const long parent = long(::getppid());
    if (parent <= 1) return std::string();
    const std::string id = std::to_string(parent) + "-" + StartTime(parent);
    fs::create_directories(base / id, ec);
    if (ec) return std::string();
    // Folders of runs whose parent is gone (or is another process by now).
    for (auto it = fs::directory_iterator(base, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
      const std::string name = it->path().filename().string();
      const size_t dash = name.find('-');
      if (name == id || dash == std::string::npos) continue;
      const std::string pid = name.substr(0, dash);
      if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
      if (StartTime(std::stol(pid)) != name.substr(dash + 1)) {
        std::error_code rm;
        fs::remove_all(it->path(), rm);
      }
    }
    return (base / id).string();
  }();
  return dir;
}

std::string SharedFolder(const std::string& name, const std::function<void(const std::string&)>& make) {
  const std::string dir = RunSharedDir();
  if (dir.empty()) {
    const std::string own = TempDir() + "/" + name;
    fs::create_directories(own);
    make(own);
    return own;
  }
  const std::string target = dir + "/" + name;
  FileLock lock(target + ".lock");
  std::error_code ec;
  if (fs::is_directory(target, ec)) return target;
  const std::string tmp = target + ".tmp-" + std::to_string(::getpid());
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  make(tmp);
  fs::rename(tmp, target, ec);
  if (ec) {
    ADD_FAILURE() << "cannot move " << tmp << " to " << target << ": " << ec.message();
    return tmp;
  }
  return target;
}

RenderResult CheckedRender(const std::string& path, int size, const RenderSettings& settings, const SceneEdit& edit,
                           const std::string& edit_key) {
  RenderResult r;
  const std::string key = edit && edit_key.empty() ? "" : RenderKey(path, size, settings, edit_key);
  const std::string dir = key.empty() ? "" : RunSharedDir();
  if (dir.empty()) {
    r = RenderNow(path, size, settings, edit);
  } else {
    std::error_code ec;
    fs::create_directories(dir + "/renders", ec);
    const std::string file = dir + "/renders/" + Hex(Fnv1a(key)) + ".render";
    FileLock lock(file + ".lock");
    if (!ReadRender(file, key, &r)) {
      r = RenderNow(path, size, settings, edit);
      WriteRender(file, key, r);
    }
  }
  // The kernels drop every invalid contribution whole: nothing non-finite reaches the
  // film's sums or a chain's state.
  EXPECT_EQ(r.stats.nonfinite_film_values, 0u) << MethodName(settings.method) << " " << path;
  EXPECT_EQ(r.stats.mmlt.nonfinite_chain_values, 0u) << MethodName(settings.method) << " " << path;
  size_t invalid = 0;
  for (const Image* img : {&r.direct, &r.indirect, &r.indirect_omc, &r.indirect_mcmc})
    for (float v : img->data) invalid += !(std::isfinite(v) && v >= 0.0f);
  EXPECT_EQ(invalid, 0u) << MethodName(settings.method) << " " << path;
  // The selective method's importance: in (0, 1] everywhere; its noise finite and >= 0,
  // and for the paper's rule (normalised by the image maximum) at most 1.
  size_t bad_mask = 0;
  const float most = settings.mask.rule == MaskRule::kPaper ? 1.0f : 3.4e38f;
  for (float a : r.mask.alpha) bad_mask += !(a > 0.0f && a <= 1.0f);
  for (float n : r.mask.noise) bad_mask += !(n >= 0.0f && n <= most);
  EXPECT_EQ(bad_mask, 0u) << MethodName(settings.method) << " " << path;
  return r;
}

}  // namespace selmlt::test
