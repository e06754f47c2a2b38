// Image files: multilayer float32 OpenEXR and 8-bit sRGB PNG output (both atomic:
// written to a temporary file beside the target, then renamed), and reading via OIIO.
#include "selmlt/image.h"

#include <atomic>
#include <cerrno>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <set>

#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include "image/image_internal.h"

namespace selmlt {

namespace fs = std::filesystem;
namespace OIIO = OIIO_NAMESPACE;

namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& reason) {
  throw ImageError(path + ": " + reason);
}

std::string OiioError(const std::string& specific) {
  std::string e = specific;
  std::string global = OIIO::geterror();
  if (e.empty()) e = global;
  while (!e.empty() && (e.back() == '\n' || e.back() == ' ')) e.pop_back();
  return e.empty() ? std::string("unknown OpenImageIO error") : e;
}

// ".<name>.tmp-<pid>-<n><ext>" beside `path`: the extension is kept so that anything
// choosing a format by name agrees with the format we ask for explicitly.
fs::path TempPathFor(const fs::path& path, const std::string& ext) {
  static std::atomic<unsigned> counter{0};
  fs::path dir = path.parent_path();
  std::string name = "." + path.filename().string() + ".tmp-" + std::to_string(::getpid()) +
                     "-" + std::to_string(counter.fetch_add(1)) + ext;
  return dir.empty() ? fs::path(name) : dir / name;
}

// The temporary file being written now, for RemovePartialImageFile() in a signal handler:
// a fixed buffer and a lock-free flag, the only state such a handler may read.
char g_partial_path[4096];
std::atomic<bool> g_partial{false};

// Marks `tmp` as the file being written while it lives.
class PartialFile {
 public:
  explicit PartialFile(const fs::path& tmp) {
    const std::string s = tmp.string();
    if (s.size() >= sizeof g_partial_path) return;
    g_partial.store(false);
    std::memcpy(g_partial_path, s.c_str(), s.size() + 1);
    g_partial.store(true);
    on_ = true;
  }
  ~PartialFile() {
    if (on_) g_partial.store(false);
  }
  PartialFile(const PartialFile&) = delete;
  PartialFile& operator=(const PartialFile&) = delete;

 private:
  bool on_ = false;
};

// Removes the temporary file (only a regular file, never something else found there).
void RemoveTemp(const fs::path& tmp) {
  std::error_code ec;
  if (fs::is_regular_file(fs::symlink_status(tmp, ec))) fs::remove(tmp, ec);
}

// Writes `pixels` (spec.format typed, interleaved) to a temporary file with OIIO's
// `format` writer, then renames it over `path`. Throws ImageError naming `path`.
void AtomicWrite(const std::string& path, const char* format, const std::string& ext,
                 const OIIO::ImageSpec& spec, const void* pixels) {
  if (path.empty()) throw ImageError("(empty path): no file name given");
  fs::path target(path);
  if (target.filename().empty()) Fail(path, "not a file name");
  {
    fs::path dir = target.parent_path();
    std::error_code ec;
    if (!dir.empty() && !fs::is_directory(dir, ec))
      Fail(path, "directory '" + dir.string() + "' does not exist");
  }
  fs::path tmp = TempPathFor(target, ext);
  const PartialFile partial(tmp);
  try {
    auto out = OIIO::ImageOutput::create(format);
    if (!out) Fail(path, "no " + std::string(format) + " writer: " + OiioError(""));
    if (!out->open(tmp.string(), spec)) {
      std::string err = OiioError(out->geterror());
      out.reset();
      Fail(path, "cannot write: " + err);
    }
    if (!out->write_image(spec.format, pixels)) {
      std::string err = OiioError(out->geterror());
      out->close();
      out.reset();
      Fail(path, "cannot write: " + err);
    }
    if (!out->close()) {
      std::string err = OiioError(out->geterror());
      out.reset();
      Fail(path, "cannot write: " + err);
    }
    out.reset();
    if (std::rename(tmp.c_str(), target.c_str()) != 0)
      Fail(path, std::string("cannot replace the file: ") + std::strerror(errno));
  } catch (const ImageError&) {
    RemoveTemp(tmp);
    throw;
  } catch (const std::exception& e) {
    RemoveTemp(tmp);
    Fail(path, e.what());
  }
}

std::vector<std::string> ChannelNamesOf(const ImageLayer& layer, const std::string& path) {
  const int c = layer.image.channels;
  std::vector<std::string> suffix;
  if (!layer.channel_names.empty()) {
    if (int(layer.channel_names.size()) != c)
      Fail(path, "layer '" + layer.name + "' has " + std::to_string(c) + " channels but " +
                     std::to_string(layer.channel_names.size()) + " channel names");
    suffix = layer.channel_names;
  } else if (c == 1) {
    suffix = {"Y"};
  } else if (c == 3) {
    suffix = {"R", "G", "B"};
  } else if (c == 4) {
    suffix = {"R", "G", "B", "A"};
  } else {
    for (int i = 0; i < c; ++i) suffix.push_back("C" + std::to_string(i));
  }
  std::vector<std::string> names;
  for (auto& s : suffix) {
    if (s.empty()) Fail(path, "layer '" + layer.name + "' has an empty channel name");
    names.push_back(layer.name.empty() ? s : layer.name + "." + s);
  }
  return names;
}

}  // namespace

void RemovePartialImageFile() noexcept {
  if (g_partial.load()) ::unlink(g_partial_path);
}

size_t WriteExr(const std::string& path, const std::vector<ImageLayer>& layers,
                const std::map<std::string, std::string>& attributes) {
  if (layers.empty()) Fail(path, "no layers to write");
  const int w = layers[0].image.width, h = layers[0].image.height;
  if (w <= 0 || h <= 0) Fail(path, "empty image (" + std::to_string(w) + "x" + std::to_string(h) + ")");
  std::vector<std::string> names;
  std::set<std::string> seen;
  for (auto& layer : layers) {
    const Image& im = layer.image;
    if (im.width != w || im.height != h)
      Fail(path, "layer '" + layer.name + "' is " + std::to_string(im.width) + "x" +
                     std::to_string(im.height) + ", the first layer " + std::to_string(w) + "x" +
                     std::to_string(h));
    if (im.channels <= 0 || im.data.size() != im.pixels() * size_t(im.channels))
      Fail(path, "layer '" + layer.name + "' has inconsistent data");
    for (auto& n : ChannelNamesOf(layer, path)) {
      if (!seen.insert(n).second) Fail(path, "channel '" + n + "' appears twice");
      names.push_back(n);
    }
  }
  const int nch = int(names.size());
  std::vector<float> pixels(size_t(w) * h * nch);
  size_t bad = 0;
  int base = 0;
  for (auto& layer : layers) {
    const Image& im = layer.image;
    for (size_t p = 0; p < im.pixels(); ++p)
      for (int c = 0; c < im.channels; ++c) {
        float v = im.data[p * im.channels + c];
        if (!std::isfinite(v)) {
          v = 0.f;
          ++bad;
        }
        pixels[p * nch + base + c] = v;
      }
    base += im.channels;
  }
  OIIO::ImageSpec spec(w, h, nch, OIIO::TypeDesc::FLOAT);
  spec.channelnames = names;
  spec.alpha_channel = -1;
  for (int i = 0; i < nch; ++i)
    if (names[i] == "A") spec.alpha_channel = i;
  spec.z_channel = -1;
  for (auto& [k, v] : attributes) spec.attribute(k, v);
  spec.attribute("compression", "zip");
  AtomicWrite(path, "openexr", ".exr", spec, pixels.data());
  return bad;
}

Image ToneMapSrgb(const Image& image, float exposure_ev) {
  const double scale = std::exp2(double(exposure_ev));
  Image out(image.width, image.height, 3);
  for (size_t p = 0; p < image.pixels(); ++p)
    for (int c = 0; c < 3; ++c) {
      int src = image.channels >= 3 ? c : 0;
      out.data[p * 3 + c] = float(detail::SrgbD(double(image.data[p * image.channels + src]) * scale));
    }
  return out;
}

void WritePngSrgb(const std::string& path, const Image& srgb) {
  if (srgb.width <= 0 || srgb.height <= 0) Fail(path, "empty image");
  if (srgb.channels != 3 || srgb.data.size() != srgb.pixels() * 3) Fail(path, "image has inconsistent data");
  std::vector<unsigned char> pixels(srgb.pixels() * 3);
  for (size_t i = 0; i < pixels.size(); ++i) {
    float v = srgb.data[i];
    pixels[i] = (unsigned char)std::lround(255.0 * (v > 0.0f ? std::min(v, 1.0f) : 0.0f));
  }
  OIIO::ImageSpec spec(srgb.width, srgb.height, 3, OIIO::TypeDesc::UINT8);
  AtomicWrite(path, "png", ".png", spec, pixels.data());
}

void WritePng(const std::string& path, const Image& image, float exposure_ev) {
  if (image.width <= 0 || image.height <= 0) Fail(path, "empty image");
  if (image.channels <= 0 || image.data.size() != image.pixels() * size_t(image.channels))
    Fail(path, "image has inconsistent data");
  WritePngSrgb(path, ToneMapSrgb(image, exposure_ev));
}

Image ReadImage(const std::string& path, const std::string& layer) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) Fail(path, "cannot open: " + OiioError(""));
  const OIIO::ImageSpec& spec = in->spec();
  const int nch = spec.nchannels;
  if (spec.width <= 0 || spec.height <= 0 || nch <= 0) Fail(path, "cannot open: empty image");
  auto find = [&](const std::string& name) {
    for (int i = 0; i < nch; ++i)
      if (std::string(spec.channel_name(i)) == name) return i;
    return -1;
  };
  int idx[3] = {-1, -1, -1};
  const std::string prefix = layer.empty() ? "" : layer + ".";
  idx[0] = find(prefix + "R");
  idx[1] = find(prefix + "G");
  idx[2] = find(prefix + "B");
  if (idx[0] < 0 || idx[1] < 0 || idx[2] < 0) {
    int y = find(prefix + "Y");
    if (y >= 0) {
      idx[0] = idx[1] = idx[2] = y;
    } else if (layer.empty() && nch == 1) {
      idx[0] = idx[1] = idx[2] = 0;
    } else if (!layer.empty()) {
      bool any = false;
      for (int i = 0; i < nch; ++i)
        if (std::string(spec.channel_name(i)).compare(0, prefix.size(), prefix) == 0) any = true;
      if (!any) Fail(path, "has no layer '" + layer + "'");
      Fail(path, "layer '" + layer + "' has no channels R,G,B");
    } else {
      Fail(path, "has no channels R,G,B");
    }
  }
  std::vector<float> all(size_t(spec.width) * spec.height * nch);
  if (!in->read_image(0, 0, 0, nch, OIIO::TypeDesc::FLOAT, all.data()))
    Fail(path, "cannot read: " + OiioError(in->geterror()));
  in->close();
  Image out(spec.width, spec.height, 3);
  for (size_t p = 0; p < out.pixels(); ++p)
    for (int c = 0; c < 3; ++c) out.data[p * 3 + c] = all[p * nch + idx[c]];
  return out;
}

}  // namespace selmlt
