// Hand-written glTF files for tests: a one-mesh scene whose JSON parts can be broken one
// at a time (MiniGltf), a minimal PNG writer, and helpers to write them to files.
#pragma once

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace selmlt::test {

inline std::string Base64(const std::vector<uint8_t>& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    uint32_t v = (uint32_t(in[i]) << 16) | (uint32_t(in[i + 1]) << 8) | in[i + 2];
    out += t[v >> 18], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += t[v & 63];
  }
  if (i + 1 == in.size()) {
    uint32_t v = uint32_t(in[i]) << 16;
    out += t[v >> 18], out += t[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    uint32_t v = (uint32_t(in[i]) << 16) | (uint32_t(in[i + 1]) << 8);
    out += t[v >> 18], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += '=';
  }
  return out;
}

inline std::string Num(double v) {
  std::ostringstream o;
  o.precision(9);
  o << v;
  return o.str();
}

// One mesh (one primitive) with an emissive material, a single node, an optional camera.
// Parts are plain JSON strings so that a test can break exactly one of them.
struct MiniGltf {
  std::vector<float> positions;  // xyz per vertex
  std::vector<uint32_t> indices;  // empty: non-indexed
  std::vector<float> normals;     // empty: none
  std::vector<float> uvs;         // empty: none (TEXCOORD_0)
  std::string material = R"({"name":"glow","emissiveFactor":[1,1,1]})";
  std::string node = R"({"name":"tri","mesh":0})";
  std::string extra_nodes;  // appended to "nodes" (",{...}")
  std::string scene_nodes = "[0]";
  std::string top;          // extra top-level members, each followed by ','
  std::string prim_extra;   // extra primitive members, each preceded by ','
  std::string buffer_uri;   // empty: data URI
  long position_count = -1;  // accessor count override
  bool no_uri = false;       // the buffer has no uri: a .glb's BIN chunk (see Glb)
  long buffer_length = -1;   // the buffer's byteLength override

  // The buffer's bytes: positions, indices, normals, uvs.
  std::vector<uint8_t> Bin() const {
    std::vector<uint8_t> bytes;
    auto put = [&](const void* p, size_t n) {
      const uint8_t* b = static_cast<const uint8_t*>(p);
      bytes.insert(bytes.end(), b, b + n);
    };
    put(positions.data(), positions.size() * 4);
    put(indices.data(), indices.size() * 4);
    put(normals.data(), normals.size() * 4);
    put(uvs.data(), uvs.size() * 4);
    return bytes;
  }

  std::string Json() const {
    std::vector<uint8_t> bytes;
    auto put = [&](const void* p, size_t n) {
      const uint8_t* b = static_cast<const uint8_t*>(p);
      bytes.insert(bytes.end(), b, b + n);
    };
    put(positions.data(), positions.size() * 4);
    const size_t pos_len = bytes.size();
    put(indices.data(), indices.size() * 4);
    const size_t idx_len = bytes.size() - pos_len;
    put(normals.data(), normals.size() * 4);
    const size_t nrm_len = bytes.size() - pos_len - idx_len;
    put(uvs.data(), uvs.size() * 4);
    const size_t uv_len = bytes.size() - pos_len - idx_len - nrm_len;
    const size_t nv = positions.size() / 3;
    std::ostringstream j;
    j << "{\"asset\":{\"version\":\"2.0\"}," << top << "\"scene\":0,\"scenes\":[{\"nodes\":"
      << scene_nodes << "}],\"nodes\":[" << node << extra_nodes << "],";
    j << "\"meshes\":[{\"name\":\"m\",\"primitives\":[{\"attributes\":{\"POSITION\":0";
    if (!normals.empty()) j << ",\"NORMAL\":2";
    if (!uvs.empty()) j << ",\"TEXCOORD_0\":3";
    j << "}";
    if (!indices.empty()) j << ",\"indices\":1";
    j << ",\"material\":0" << prim_extra << "}]}],";
    j << "\"materials\":[" << material << "],";
    j << "\"buffers\":[{\"byteLength\":"
      << (buffer_length >= 0 ? size_t(buffer_length) : bytes.size());
    if (!no_uri)
      j << ",\"uri\":\""
        << (buffer_uri.empty() ? "data:application/octet-stream;base64," + Base64(bytes)
                               : buffer_uri)
        << "\"";
    j << "}],";
    j << "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":" << pos_len << "}";
    j << ",{\"buffer\":0,\"byteOffset\":" << pos_len << ",\"byteLength\":" << idx_len << "}";
    j << ",{\"buffer\":0,\"byteOffset\":" << pos_len + idx_len << ",\"byteLength\":" << nrm_len
      << "}";
    j << ",{\"buffer\":0,\"byteOffset\":" << pos_len + idx_len + nrm_len
      << ",\"byteLength\":" << uv_len << "}],";
    j << "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":"
      << (position_count >= 0 ? size_t(position_count) : nv) << ",\"type\":\"VEC3\"}";
    j << ",{\"bufferView\":1,\"componentType\":5125,\"count\":" << indices.size()
      << ",\"type\":\"SCALAR\"}";
    j << ",{\"bufferView\":2,\"componentType\":5126,\"count\":" << normals.size() / 3
      << ",\"type\":\"VEC3\"}";
    j << ",{\"bufferView\":3,\"componentType\":5126,\"count\":" << uvs.size() / 2
      << ",\"type\":\"VEC2\"}]}";
    return j.str();
  }
};

// A minimal PNG (8-bit, no filtering, stored deflate blocks). color_type: 0 grey,
// 2 RGB, 6 RGBA.
inline std::vector<uint8_t> Png(uint32_t w, uint32_t h, int color_type, const std::vector<uint8_t>& px) {
  const int channels = color_type == 0 ? 1 : color_type == 2 ? 3 : 4;
  std::vector<uint8_t> raw;
  for (uint32_t y = 0; y < h; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), px.begin() + long(y * w * channels),
               px.begin() + long((y + 1) * w * channels));
  }
  std::vector<uint8_t> z = {0x78, 0x01};
  for (size_t off = 0; off < raw.size() || off == 0;) {
    size_t n = std::min<size_t>(65535, raw.size() - off);
    bool last = off + n >= raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(uint8_t(n)), z.push_back(uint8_t(n >> 8));
    z.push_back(uint8_t(~n)), z.push_back(uint8_t(~n >> 8));
    z.insert(z.end(), raw.begin() + long(off), raw.begin() + long(off + n));
    off += n;
    if (last) break;
  }
  uint32_t a = 1, b = 0;
  for (uint8_t c : raw) a = (a + c) % 65521, b = (b + a) % 65521;
  uint32_t adler = (b << 16) | a;
  for (int k = 3; k >= 0; --k) z.push_back(uint8_t(adler >> (8 * k)));

  std::vector<uint8_t> out = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};
  auto be32 = [](std::vector<uint8_t>& v, uint32_t x) {
    for (int k = 3; k >= 0; --k) v.push_back(uint8_t(x >> (8 * k)));
  };
  auto chunk = [&](const char* type, const std::vector<uint8_t>& data) {
    be32(out, uint32_t(data.size()));
    std::vector<uint8_t> body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    uint32_t crc = 0xffffffffu;
    for (uint8_t c : body) {
      crc ^= c;
      for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
    out.insert(out.end(), body.begin(), body.end());
    be32(out, crc ^ 0xffffffffu);
  };
  std::vector<uint8_t> ihdr;
  be32(ihdr, w);
  be32(ihdr, h);
  ihdr.insert(ihdr.end(), {8, uint8_t(color_type), 0, 0, 0});
  chunk("IHDR", ihdr);
  chunk("IDAT", z);
  chunk("IEND", {});
  return out;
}

inline std::string PngUri(const std::vector<uint8_t>& png) {
  return "data:image/png;base64," + Base64(png);
}

// A unit quad in the z = 0 plane facing +Z, as two counter-clockwise triangles.
// A .glb container: header, JSON chunk (padded with spaces), BIN chunk (padded with
// zeros; none when bin is empty).
inline std::string Glb(std::string json, std::vector<uint8_t> bin) {
  while (json.size() % 4) json += ' ';
  while (bin.size() % 4) bin.push_back(0);
  std::string out;
  auto le32 = [&](uint32_t v) {
    for (int k = 0; k < 4; ++k) out += char((v >> (8 * k)) & 0xff);
  };
  const uint32_t total = uint32_t(12 + 8 + json.size() + (bin.empty() ? 0 : 8 + bin.size()));
  out += "glTF";
  le32(2);
  le32(total);
  le32(uint32_t(json.size()));
  le32(0x4E4F534Au);
  out += json;
  if (!bin.empty()) {
    le32(uint32_t(bin.size()));
    le32(0x004E4942u);
    out.append(reinterpret_cast<const char*>(bin.data()), bin.size());
  }
  return out;
}

inline MiniGltf Quad() {
  MiniGltf g;
  g.positions = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
  g.indices = {0, 1, 2, 0, 2, 3};
  return g;
}

inline std::string Write(const std::string& dir, const std::string& name, const std::string& text) {
  std::string path = dir + "/" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

}  // namespace selmlt::test
