// Image files (multilayer EXR, PNG), block means and the error measures.
#include "selmlt/image.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>

#include "test_support.h"

namespace selmlt {
namespace {

namespace fs = std::filesystem;
using test::SharedDir;
using test::TempDir;

std::vector<std::string> FilesIn(const std::string& dir) {
  std::vector<std::string> names;
  for (auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}

std::string ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

bool SameBits(float a, float b) { return std::memcmp(&a, &b, sizeof a) == 0; }

Image Ramp(int w, int h, int c, float scale) {
  Image im(w, h, c);
  for (size_t i = 0; i < im.data.size(); ++i) im.data[i] = scale * float(i + 1);
  return im;
}

std::string RefPath(const std::string& name) { return SharedDir() + "/refs/" + name; }

TEST(Image, ExrMultilayerRoundTrip) {
  const std::string dir = TempDir();
  const std::string path = dir + "/multi.exr";
  Image main(3, 2, 3);
  const float values[] = {0.f,     1e-20f,   1e-40f /* denormal */, 0.123456789f, 1.f,
                          65504.f, 65520.f,  70000.5f, 1e6f,         3.4e38f,      7.25f,
                          1e-3f,   0.333333f, 2.f,     123456.789f,  1e-7f,        42.f,
                          0.5f};
  ASSERT_EQ(main.data.size(), std::size(values));
  std::copy(std::begin(values), std::end(values), main.data.begin());
  Image direct = Ramp(3, 2, 3, 1000.5f);  // up to 18009, with fractions
  direct.at(2, 1, 2) = 1.5e5f;
  Image albedo = Ramp(3, 2, 1, 0.01f);
  Image gbuffer = Ramp(3, 2, 3, 3.f);
  Image rgba = Ramp(3, 2, 4, 0.25f);
  std::vector<ImageLayer> layers = {
      {"", main, {}},
      {"direct", direct, {}},
      {"albedo", albedo, {}},
      {"gbuffer", gbuffer, {"object", "material", "depth"}},
      {"beauty", rgba, {}},
  };
  size_t bad = WriteExr(path, layers, {{"selmlt:method", "mlt"}, {"selmlt:spp", "1024"}});
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(FilesIn(dir), std::vector<std::string>{"multi.exr"});

  Image back = ReadImage(path);
  ASSERT_EQ(back.width, 3);
  ASSERT_EQ(back.height, 2);
  ASSERT_EQ(back.channels, 3);
  for (size_t i = 0; i < main.data.size(); ++i)
    EXPECT_TRUE(SameBits(back.data[i], main.data[i])) << i << ": " << back.data[i] << " vs " << main.data[i];

  Image d = ReadImage(path, "direct");
  ASSERT_EQ(d.data.size(), direct.data.size());
  for (size_t i = 0; i < d.data.size(); ++i) EXPECT_TRUE(SameBits(d.data[i], direct.data[i])) << i;

  Image a = ReadImage(path, "albedo");  // one channel "albedo.Y", replicated
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x)
      for (int c = 0; c < 3; ++c) EXPECT_TRUE(SameBits(a.at(x, y, c), albedo.at(x, y, 0)));

  Image b = ReadImage(path, "beauty");
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x)
      for (int c = 0; c < 3; ++c) EXPECT_TRUE(SameBits(b.at(x, y, c), rgba.at(x, y, c)));

  // The header: float32 channels with the expected names, ZIP, the string attributes.
  auto in = OIIO::ImageInput::open(path);
  ASSERT_TRUE(in);
  const OIIO::ImageSpec& spec = in->spec();
  EXPECT_EQ(spec.nchannels, 3 + 3 + 1 + 3 + 4);
  std::vector<std::string> expected = {"R", "G", "B", "direct.R", "direct.G", "direct.B",
                                       "albedo.Y", "gbuffer.object", "gbuffer.material",
                                       "gbuffer.depth", "beauty.R", "beauty.G", "beauty.B",
                                       "beauty.A"};
  for (auto& n : expected) {
    int found = -1;
    for (int i = 0; i < spec.nchannels; ++i)
      if (spec.channel_name(i) == n) found = i;
    ASSERT_GE(found, 0) << n;
    EXPECT_EQ(spec.channelformat(found), OIIO::TypeDesc::FLOAT) << n;
    if (n == "gbuffer.depth") {
      std::vector<float> px(size_t(spec.width) * spec.height);
      ASSERT_TRUE(in->read_image(0, 0, found, found + 1, OIIO::TypeDesc::FLOAT, px.data()));
      for (int y = 0; y < 2; ++y)
        for (int x = 0; x < 3; ++x) EXPECT_EQ(px[y * 3 + x], gbuffer.at(x, y, 2));
    }
  }
  EXPECT_EQ(spec.get_string_attribute("compression"), "zip");
  EXPECT_EQ(spec.get_string_attribute("selmlt:method"), "mlt");
  EXPECT_EQ(spec.get_string_attribute("selmlt:spp"), "1024");
  in->close();
}

TEST(Image, ReadErrorsNameThePath) {
  const std::string dir = TempDir();
  const std::string path = dir + "/g.exr";
  WriteExr(path, {{"", Ramp(2, 2, 3, 1.f), {}}, {"gbuffer", Ramp(2, 2, 2, 1.f), {"object", "depth"}}});
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const ImageError& e) {
      return std::string(e.what());
    }
    return std::string("(no ImageError)");
  };
  std::string m = message([&] { ReadImage(path, "nosuch"); });
  EXPECT_NE(m.find(path), std::string::npos) << m;
  EXPECT_NE(m.find("has no layer 'nosuch'"), std::string::npos) << m;
  m = message([&] { ReadImage(path, "gbuffer"); });
  EXPECT_NE(m.find(path), std::string::npos) << m;
  EXPECT_NE(m.find("no channels R,G,B"), std::string::npos) << m;
  m = message([&] { ReadImage(dir + "/missing.exr"); });
  EXPECT_NE(m.find(dir + "/missing.exr"), std::string::npos) << m;
  EXPECT_NE(m.find("cannot open"), std::string::npos) << m;

  const std::string only = dir + "/only_layer.exr";
  WriteExr(only, {{"gbuffer", Ramp(2, 2, 2, 1.f), {"object", "depth"}}});
  m = message([&] { ReadImage(only); });
  EXPECT_NE(m.find(only), std::string::npos) << m;
  EXPECT_NE(m.find("has no channels R,G,B"), std::string::npos) << m;
}

TEST(Image, ExrNanInfBecomeZeroAndAreCounted) {
  const std::string dir = TempDir();
  const std::string path = dir + "/nan.exr";
  Image im(2, 2, 3);
  for (auto& v : im.data) v = 2.f;
  im.at(0, 0, 0) = std::numeric_limits<float>::quiet_NaN();
  im.at(1, 0, 1) = std::numeric_limits<float>::infinity();
  im.at(1, 1, 2) = -std::numeric_limits<float>::infinity();
  Image aux(2, 2, 1);
  aux.at(0, 1, 0) = std::numeric_limits<float>::signaling_NaN();
  EXPECT_EQ(WriteExr(path, {{"", im, {}}, {"aux", aux, {}}}), 4u);
  Image back = ReadImage(path);
  EXPECT_EQ(back.at(0, 0, 0), 0.f);
  EXPECT_EQ(back.at(1, 0, 1), 0.f);
  EXPECT_EQ(back.at(1, 1, 2), 0.f);
  EXPECT_EQ(back.at(0, 0, 1), 2.f);
  EXPECT_EQ(ReadImage(path, "aux").at(0, 1, 0), 0.f);
}

TEST(Image, WriteIntoMissingDirectoryThrowsAndLeavesNothing) {
  const std::string dir = TempDir();
  const std::string path = dir + "/no/such/dir/out.exr";
  try {
    WriteExr(path, {{"", Image(2, 2), {}}});
    FAIL() << "no ImageError";
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  const std::string png = dir + "/missing/out.png";
  try {
    WritePng(png, Image(2, 2));
    FAIL() << "no ImageError";
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find(png), std::string::npos) << e.what();
  }
  EXPECT_TRUE(FilesIn(dir).empty());
}

TEST(Image, ExistingFileReplacedOnlyOnSuccess) {
  const std::string dir = TempDir();
  const std::string path = dir + "/out.exr";
  Image first(2, 2);
  for (auto& v : first.data) v = 1.f;
  WriteExr(path, {{"", first, {}}});
  const std::string before = ReadBytes(path);

  // Layers of different sizes: refused before anything is written.
  EXPECT_THROW(WriteExr(path, {{"", Image(2, 2), {}}, {"x", Image(3, 2), {}}}), ImageError);
  EXPECT_EQ(ReadBytes(path), before);
  EXPECT_THROW(WriteExr(path, {}), ImageError);
  EXPECT_EQ(ReadBytes(path), before);
  EXPECT_EQ(FilesIn(dir), std::vector<std::string>{"out.exr"});

  // A target that cannot be replaced (a non-empty directory): the temporary file goes.
  const std::string blocked = dir + "/blocked.exr";
  fs::create_directories(blocked + "/inside");
  try {
    WriteExr(blocked, {{"", first, {}}});
    FAIL() << "no ImageError";
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find(blocked), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_directory(blocked + "/inside"));
  auto names = FilesIn(dir);
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"blocked.exr", "out.exr"}));

  // A successful write replaces it.
  Image second(2, 2);
  for (auto& v : second.data) v = 3.f;
  WriteExr(path, {{"", second, {}}});
  EXPECT_EQ(ReadImage(path).at(1, 1, 2), 3.f);
  EXPECT_EQ(FilesIn(dir).size(), 2u);
}

TEST(Image, PngSrgbValues) {
  const std::string dir = TempDir();
  const std::string path = dir + "/t.png";
  Image im(5, 1);
  const float lin[5] = {0.5f, 0.0031308f * 0.5f, 2.f, -1.f, std::numeric_limits<float>::quiet_NaN()};
  for (int x = 0; x < 5; ++x)
    for (int c = 0; c < 3; ++c) im.at(x, 0, c) = lin[x];
  im.at(0, 0, 1) = 0.f;
  WritePng(path, im);
  EXPECT_EQ(FilesIn(dir), std::vector<std::string>{"t.png"});

  auto in = OIIO::ImageInput::open(path);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->spec().nchannels, 3);
  EXPECT_EQ(in->spec().format, OIIO::TypeDesc::UINT8);
  std::vector<unsigned char> px(15);
  ASSERT_TRUE(in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, px.data()));
  in->close();
  const int low = int(std::lround(255 * 12.92 * 0.0015654));
  ASSERT_EQ(low, 5);
  const int expected[15] = {188, 0, 188, low, low, low, 255, 255, 255, 0, 0, 0, 0, 0, 0};
  for (int i = 0; i < 15; ++i) EXPECT_EQ(int(px[i]), expected[i]) << i;

  // Exposure: 0.125 * 2^2 = 0.5; a grey (one channel) image.
  Image grey(1, 1, 1);
  grey.data[0] = 0.125f;
  WritePng(path, grey, 2.f);
  Image back = ReadImage(path);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(int(std::lround(back.at(0, 0, c) * 255)), 188);
}

TEST(Image, LinearToSrgb) {
  EXPECT_FLOAT_EQ(LinearToSrgb(0.f), 0.f);
  EXPECT_FLOAT_EQ(LinearToSrgb(1.f), 1.f);
  EXPECT_FLOAT_EQ(LinearToSrgb(0.001f), 0.01292f);
  EXPECT_NEAR(LinearToSrgb(0.5f), 1.055 * std::pow(0.5, 1 / 2.4) - 0.055, 1e-7);
  EXPECT_NEAR(LinearToSrgb(0.0031308f), 12.92 * 0.0031308, 1e-6);  // the pieces meet
  EXPECT_FLOAT_EQ(LinearToSrgb(0.0031307f), float(12.92 * double(0.0031307f)));
}

TEST(Image, BlockMeanHandComputed) {
  Image im(4, 4, 1);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) im.at(x, y, 0) = float(y * 4 + x);
  Image b = BlockMean(im, 2);
  ASSERT_EQ(b.width, 2);
  ASSERT_EQ(b.height, 2);
  ASSERT_EQ(b.channels, 1);
  EXPECT_FLOAT_EQ(b.at(0, 0, 0), 2.5f);   // (0+1+4+5)/4
  EXPECT_FLOAT_EQ(b.at(1, 0, 0), 4.5f);   // (2+3+6+7)/4
  EXPECT_FLOAT_EQ(b.at(0, 1, 0), 10.5f);  // (8+9+12+13)/4
  EXPECT_FLOAT_EQ(b.at(1, 1, 0), 12.5f);  // (10+11+14+15)/4
  Image b3 = BlockMean(im, 3);  // the partial blocks are dropped
  ASSERT_EQ(b3.width, 1);
  ASSERT_EQ(b3.height, 1);
  EXPECT_FLOAT_EQ(b3.at(0, 0, 0), 5.f);  // (0+1+2+4+5+6+8+9+10)/9
  Image same = BlockMean(im, 1);
  EXPECT_EQ(same.data, im.data);

  Image rgb(2, 2, 3);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 2; ++x) {
      rgb.at(x, y, 0) = 1.f;
      rgb.at(x, y, 1) = float(x + 2 * y);
      rgb.at(x, y, 2) = 10.f * float(x);
    }
  Image m = BlockMean(rgb, 2);
  EXPECT_FLOAT_EQ(m.at(0, 0, 0), 1.f);
  EXPECT_FLOAT_EQ(m.at(0, 0, 1), 1.5f);
  EXPECT_FLOAT_EQ(m.at(0, 0, 2), 5.f);
  EXPECT_THROW(BlockMean(im, 0), ImageError);
}

TEST(Image, CompareImagesHandComputed) {
  Image t(2, 1), r(2, 1);
  const float tv[6] = {0.5f, 0.5f, 0.5f, 1.f, 0.f, 2.f};
  const float rv[6] = {0.4f, 0.5f, 0.6f, 1.f, 0.1f, 1.f};
  std::copy(tv, tv + 6, t.data.begin());
  std::copy(rv, rv + 6, r.data.begin());
  ImageMetrics m = CompareImages(t, r);
  // Differences 0.1, 0, -0.1, 0, -0.1, 1.
  EXPECT_NEAR(m.mse, (0.01 + 0.01 + 0.01 + 1.0) / 6, 1e-7);
  EXPECT_NEAR(m.rel_mse, (0.01 / 0.17 + 0.01 / 0.37 + 0.01 / 0.02 + 1.0 / 1.01) / 6, 1e-6);
  // 8-bit sRGB: T 188 188 188 255 0 255, R 170 188 203 255 89 255.
  EXPECT_NEAR(m.ldr_mse, (18.0 * 18 + 15.0 * 15 + 89.0 * 89) / 6, 1e-9);
  const double lt = (0.5 + (0.2126 + 2 * 0.0722)) / 2;
  const double lr = ((0.2126 * 0.4 + 0.7152 * 0.5 + 0.0722 * 0.6) + (0.2126 + 0.7152 * 0.1 + 0.0722)) / 2;
  EXPECT_NEAR(MeanLuminance(t), lt, 1e-7);
  EXPECT_NEAR(MeanLuminance(r), lr, 1e-7);
  EXPECT_NEAR(m.mean_ratio, lt / lr, 1e-6);

  // Only R, G, B count: an alpha channel is ignored.
  Image t4(2, 1, 4), r4(2, 1, 4);
  for (int x = 0; x < 2; ++x)
    for (int c = 0; c < 3; ++c) {
      t4.at(x, 0, c) = t.at(x, 0, c);
      r4.at(x, 0, c) = r.at(x, 0, c);
    }
  t4.at(0, 0, 3) = 100.f;
  ImageMetrics m4 = CompareImages(t4, r4);
  EXPECT_DOUBLE_EQ(m4.mse, m.mse);
  EXPECT_DOUBLE_EQ(m4.rel_mse, m.rel_mse);
  EXPECT_DOUBLE_EQ(m4.ldr_mse, m.ldr_mse);
  EXPECT_DOUBLE_EQ(m4.mean_ratio, m.mean_ratio);
}

TEST(Image, CompareSizeMismatchThrows) {
  EXPECT_THROW(CompareImages(Image(2, 2), Image(2, 3)), ImageError);
  EXPECT_THROW(CompareImages(Image(3, 2), Image(2, 2)), ImageError);
}

TEST(Image, ReferenceAgainstItself) {
  Image ref = ReadImage(RefPath("cornell-box-tungsten-256.exr"));
  ASSERT_EQ(ref.width, 256);
  ASSERT_EQ(ref.height, 256);
  ImageMetrics m = CompareImages(ref, ref);
  EXPECT_EQ(m.rel_mse, 0.0);
  EXPECT_EQ(m.mse, 0.0);
  EXPECT_EQ(m.ldr_mse, 0.0);
  EXPECT_DOUBLE_EQ(m.mean_ratio, 1.0);
}

TEST(Image, ReferenceBlockMeanAndLuminance) {
  Image ref = ReadImage(RefPath("cornell-box-tungsten-256.exr"));
  Image half = ReadImage(RefPath("cornell-box-tungsten-128.exr"));
  EXPECT_NEAR(MeanLuminance(ref), 0.240987, 1e-5);
  EXPECT_NEAR(MeanLuminance(half), 0.240987, 1e-5);
  Image b = BlockMean(ref, 2);
  ASSERT_EQ(b.width, half.width);
  ASSERT_EQ(b.height, half.height);
  double worst = 0;
  for (size_t i = 0; i < b.data.size(); ++i) {
    double rel = std::abs(double(b.data[i]) - half.data[i]) / std::max(std::abs(double(half.data[i])), 1e-30);
    if (half.data[i] == 0.f && b.data[i] == 0.f) rel = 0;
    worst = std::max(worst, rel);
  }
  EXPECT_LE(worst, 1e-5);
  ImageMetrics m = CompareImages(b, half);
  EXPECT_LT(m.rel_mse, 1e-10);
  EXPECT_NEAR(m.mean_ratio, 1.0, 1e-6);
}

}  // namespace
}  // namespace selmlt
