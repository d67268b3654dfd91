// Seeded mutation fuzzing of every reader of the project (PNG 8/16-bit, PGM/PPM, .npy, checkpoint, intrinsics
// text, pose files, path lists). Each case writes a mutated copy of a valid file and reads it back;
// the reader must either fail with an exception that names the file, or return a correct result:
//   - for formats under checksums (PNG chunks, checkpoints), a mutation that leaves the checksums
//     stale can only be read back as the original content;
//   - otherwise the result must be self-consistent (sizes, finiteness, the format's own rules).
// Run under -fsanitize=address,undefined (tools/run-tests.sh does), a wild read or write aborts.
// MONDI_FUZZ_CASES overrides the number of cases per reader (default 2000).
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "data_fixture.h"
#include "engine/crc32.h"
#include "engine/image_file.h"
#include "engine/npy.h"
#include "engine/png.h"
#include "model/checkpoint.h"
#include "train/data/formats.h"
#include "train/data/path_list.h"

using namespace mondi;
namespace fs = std::filesystem;

namespace {

using Bytes = std::string;

// splitmix64: a counter-based generator, case i of reader r is always the same mutation.
struct Gen {
  uint64_t s;
  uint64_t next() {
    uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::size_t below(std::size_t n) { return n ? std::size_t(next() % n) : 0; }
};

int n_cases() {
  const char* v = std::getenv("MONDI_FUZZ_CASES");
  return v ? std::max(1, std::atoi(v)) : 2000;
}

Bytes slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
void spit(const fs::path& p, const Bytes& b) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(b.data(), std::streamsize(b.size()));
}

uint32_t png_crc(const char* p, std::size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= uint8_t(p[i]);
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
  }
  return c ^ 0xFFFFFFFFu;
}
void put_be32(Bytes& b, std::size_t at, uint32_t v) {
  for (int k = 0; k < 4; ++k) b[at + k] = char(v >> (24 - 8 * k));
}
uint32_t get_be32(const Bytes& b, std::size_t at) {
  uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v = v << 8 | uint8_t(b[at + k]);
  return v;
}

// Offsets of the chunks of a valid PNG (length field positions).
std::vector<std::size_t> png_chunks(const Bytes& b) {
  std::vector<std::size_t> at;
  for (std::size_t p = 8; p + 12 <= b.size();) {
    at.push_back(p);
    p += 12 + get_be32(b, p);
  }
  return at;
}

const uint64_t kInteresting[] = {0,           1,          2,          7,          0x7F,       0xFF,
                                 0x7FFF,      0xFFFF,     0x7FFFFFFF, 0x80000000, 0xFFFFFFFF, 0x100000000ull,
                                 1ull << 61,  (1ull << 61) + 1, 0x7FFFFFFFFFFFFFFFull, ~0ull};

// Generic mutations: bit flips, truncation, insertion, overwrite, duplication, "interesting" integers.
Bytes mutate_generic(const Bytes& in, Gen& g) {
  Bytes b = in;
  switch (g.below(6)) {
    case 0:
      for (std::size_t k = 0, n = 1 + g.below(4); k < n && !b.empty(); ++k) b[g.below(b.size())] ^= char(1 << g.below(8));
      break;
    case 1: b.resize(g.below(b.size())); break;
    case 2: {
      Bytes ins(1 + g.below(16), '\0');
      for (char& c : ins) c = char(g.next());
      b.insert(g.below(b.size() + 1), ins);
      break;
    }
    case 3:
      for (std::size_t at = g.below(b.size()), n = 1 + g.below(8), k = 0; k < n && at + k < b.size(); ++k)
        b[at + k] = char(g.next());
      break;
    case 4: {
      const std::size_t from = g.below(b.size()), n = std::min<std::size_t>(1 + g.below(32), b.size() - from);
      b.insert(g.below(b.size() + 1), in.substr(from, n));
      break;
    }
    default: {
      const uint64_t v = kInteresting[g.below(std::size(kInteresting))];
      const std::size_t width = g.below(2) ? 8 : 4;
      if (b.size() >= width) {
        const std::size_t at = g.below(b.size() - width + 1);
        std::memcpy(b.data() + at, &v, width);  // little-endian field (npy, checkpoint)
        if (g.below(2)) std::reverse(b.begin() + std::ptrdiff_t(at), b.begin() + std::ptrdiff_t(at + width));  // big-endian (PNG)
      }
    }
  }
  return b;
}

// PNG-aware mutations whose result passes the CRC check, so the checks behind it are exercised:
// damaged lengths, huge IHDR sizes, invalid bit depths, damaged (but re-checksummed) deflate data.
// Returns true when the CRCs were fixed (the content may legitimately differ from the original).
bool mutate_png(Bytes& b, Gen& g) {
  const auto chunks = png_chunks(b);
  const std::size_t c = chunks[g.below(chunks.size())];
  switch (g.below(4)) {
    case 0:  // length field (CRC left as is)
      put_be32(b, c, uint32_t(kInteresting[g.below(std::size(kInteresting))] + g.below(3)));
      return false;
    case 1: {  // IHDR width/height/depth/colour type, CRC recomputed
      const std::size_t ih = chunks[0];
      const std::size_t field = g.below(4);
      if (field < 2) put_be32(b, ih + 8 + 4 * field, uint32_t(kInteresting[g.below(std::size(kInteresting))]));
      else b[ih + 8 + 8 + (field - 2)] = char(g.below(2) ? g.next() : g.below(17));
      put_be32(b, ih + 8 + 13, png_crc(b.data() + ih + 4, 17));
      return true;
    }
    default: {  // bytes inside a chunk's data, CRC recomputed
      const uint32_t len = get_be32(b, c);
      if (len == 0) return false;
      for (std::size_t k = 0, n = 1 + g.below(6); k < n; ++k) b[c + 8 + g.below(len)] = char(g.next());
      put_be32(b, c + 8 + len, png_crc(b.data() + c + 4, 4 + len));
      return true;
    }
  }
}

struct Outcome {
  int errors = 0, reads = 0;
};

// Runs `cases` mutations of `seed_file`; `read` returns normally for a read it has checked itself.
Outcome fuzz(const std::string& name, const Bytes& seed_bytes, const fs::path& dir, uint64_t stream,
             const std::function<bool(Bytes&, Gen&)>& mutate, const std::function<void(const std::string&, bool)>& read) {
  Outcome o;
  const int n = n_cases();
  for (int i = 0; i < n; ++i) {
    Gen g{stream * 0x100000000ull + uint64_t(i)};
    Bytes b = seed_bytes;
    const bool content_may_change = mutate(b, g);
    const std::string path = (dir / (name + "_case.bin")).string();
    spit(path, b);
    try {
      read(path, content_may_change && b != seed_bytes);
      ++o.reads;
    } catch (const std::exception& e) {
      const std::string what = e.what();
      INFO("case " << i << " of " << name << ": " << what);
      CHECK(what.find(path) != std::string::npos);
      ++o.errors;
    }
  }
  MESSAGE(name << ": " << n << " cases, " << o.errors << " clean errors, " << o.reads << " correct reads");
  return o;
}

bool generic_or_png(Bytes& b, Gen& g) {
  if (g.below(3) == 0) return mutate_png(b, g);
  b = mutate_generic(b, g);
  return false;
}
bool generic_only(Bytes& b, Gen& g) {
  b = mutate_generic(b, g);
  return false;
}

}  // namespace

TEST_CASE("fuzz: 16-bit depth PNG reader") {
  const fs::path dir = data::testing::temp_folder("fuzz_png16");
  Image16 img;
  img.H = 12, img.W = 16;
  for (int i = 0; i < img.H * img.W; ++i) img.px.push_back(uint16_t((i * 2654435761u) >> 16));
  write_png16((dir / "seed.png").string(), img);
  const Bytes seed = slurp(dir / "seed.png");
  fuzz("png16", seed, dir, 1, generic_or_png, [&](const std::string& p, bool may_change) {
    Image16 r = read_png16(p);
    REQUIRE(r.px.size() == std::size_t(r.H) * std::size_t(r.W));
    if (!may_change) {
      CHECK(r.H == img.H);
      CHECK(r.W == img.W);
      CHECK(r.px == img.px);
    }
  });
  fs::remove_all(dir);
}

TEST_CASE("fuzz: 8-bit RGB PNG reader") {
  const fs::path dir = data::testing::temp_folder("fuzz_png8");
  Image8 img;
  img.H = 10, img.W = 14, img.C = 3;
  for (int i = 0; i < img.H * img.W * 3; ++i) img.px.push_back(uint8_t((i * 40503u) >> 7));
  write_png8((dir / "seed.png").string(), img);
  const Bytes seed = slurp(dir / "seed.png");
  fuzz("png8", seed, dir, 2, generic_or_png, [&](const std::string& p, bool may_change) {
    Image8 r = read_png8(p, 3);
    REQUIRE(r.px.size() == std::size_t(r.H) * std::size_t(r.W) * 3);
    if (!may_change) CHECK(r.px == img.px);
  });
  fs::remove_all(dir);
}

TEST_CASE("fuzz: PGM/PPM readers (binary and ASCII)") {
  const fs::path dir = data::testing::temp_folder("fuzz_pnm");
  // No checksum: a mutated file that still parses must still describe a consistent raster.
  Bytes p5 = "P5\n# depth\n6 4\n65535\n";
  for (int i = 0; i < 24; ++i) p5 += char(i * 7), p5 += char(i * 13);
  fuzz("pgm16", p5, dir, 9, generic_only, [&](const std::string& p, bool) {
    Image16 r = read_image16(p);
    REQUIRE(r.px.size() == std::size_t(r.H) * std::size_t(r.W));
  });
  Bytes p3 = "P3\n3 2\n200\n";
  for (int i = 0; i < 18; ++i) p3 += std::to_string(i * 11) + (i % 3 == 2 ? "\n" : " ");
  fuzz("ppm_ascii", p3, dir, 10, generic_only, [&](const std::string& p, bool) {
    Image8 r = read_image8(p, 3);
    REQUIRE(r.px.size() == std::size_t(r.H) * std::size_t(r.W) * 3);
  });
  fs::remove_all(dir);
}

TEST_CASE("fuzz: .npy reader") {
  const fs::path dir = data::testing::temp_folder("fuzz_npy");
  save_npy((dir / "seed.npy").string(), Tensor::from({3, 3}, std::vector<float>{500, 0, 320, 0, 500, 240, 0, 0, 1}));
  const Bytes seed = slurp(dir / "seed.npy");
  const std::vector<std::string> shapes = {"(2305843009213693953,)", "(-1,)", "(3,3", "((3,)", "(,)",
                                           "(1099511627777,)",       "(4294967296, 4294967296)",
                                           "(9223372036854775807,)", "(3, 3, 1, 1, 1, 1, 1, 1, 1, 1)", "()"};
  auto mutate = [&](Bytes& b, Gen& g) {
    if (g.below(4) == 0) {  // a hostile shape in an otherwise well-formed header
      const auto at = b.find("(3, 3)");
      if (at != std::string::npos) b.replace(at, 6, shapes[g.below(shapes.size())]);
      return true;
    }
    b = mutate_generic(b, g);
    return true;  // no checksum: the values may change
  };
  fuzz("npy", seed, dir, 3, mutate, [&](const std::string& p, bool) {
    Tensor t = load_npy(p, DType::F64);
    uint64_t n = 1;
    for (int64_t d : t.shape()) n *= uint64_t(d);
    CHECK(n == uint64_t(t.numel()));
  });
  fs::remove_all(dir);
}

namespace {
// A checkpoint with arbitrary header fields and valid CRCs, for shapes the writer would never emit.
Bytes forged_checkpoint(const std::vector<int64_t>& dims, uint64_t nbytes, const Bytes& data) {
  Bytes b("MONDICKP", 8);
  auto pod = [&](auto v) { b.append(reinterpret_cast<const char*>(&v), sizeof v); };
  pod(uint32_t(1));
  pod(uint32_t(0));  // no metadata
  pod(uint32_t(1));
  pod(uint32_t(1));
  b += "w";
  pod(uint8_t(0));
  pod(uint8_t(dims.size()));
  for (int64_t d : dims) pod(d);
  pod(nbytes);
  pod(crc32(data.data(), data.size()));
  b += data;
  const uint32_t crc = crc32(b.data(), b.size());
  b += "MONDIEND";
  pod(crc);
  return b;
}
}  // namespace

TEST_CASE("fuzz: checkpoint reader") {
  const fs::path dir = data::testing::temp_folder("fuzz_ckpt");
  model::Checkpoint c;
  c.meta["format"] = "mondi-train";
  c.meta["step"] = "12";
  c.add("depth.w", Tensor::from({2, 3}, std::vector<float>{1, 2, 3, 4, 5, 6}));
  c.add("depth.b", Tensor::from({3}, std::vector<double>{0.5, -1, 2}));
  model::save_checkpoint((dir / "seed.mondi").string(), c);
  const Bytes seed = slurp(dir / "seed.mondi");
  const Bytes four_floats(16, '\0');
  const std::vector<std::pair<std::vector<int64_t>, uint64_t>> forged = {
      {{(int64_t(1) << 61) + 1}, 8},         {{int64_t(1) << 62, 4}, 0}, {{-1}, 4},
      {{4}, 16 + (uint64_t(1) << 63)},       {{4}, ~uint64_t(0)},        {{2, 2}, 16},
      {{int64_t(1) << 31, int64_t(1) << 31, 4}, 16}};
  auto mutate = [&](Bytes& b, Gen& g) {
    if (g.below(5) == 0) {
      const auto& f = forged[g.below(forged.size())];
      b = forged_checkpoint(f.first, f.second, four_floats);
      return true;
    }
    b = mutate_generic(b, g);
    return false;
  };
  fuzz("checkpoint", seed, dir, 4, mutate, [&](const std::string& p, bool may_change) {
    model::Checkpoint r = model::load_checkpoint(p);
    for (auto& [name, t] : r.tensors) CHECK(t.bytes() == std::size_t(t.numel()) * dtype_size(t.dtype()));
    if (!may_change) {
      REQUIRE(r.tensors.size() == 2);
      CHECK(r.meta == c.meta);
      CHECK(r.get("depth.w").to_vector() == c.get("depth.w").to_vector());
      CHECK(r.get("depth.b").to_vector() == c.get("depth.b").to_vector());
    }
  });
  fs::remove_all(dir);
}

TEST_CASE("fuzz: intrinsics and pose text readers") {
  const fs::path dir = data::testing::temp_folder("fuzz_text");
  const data::Mat3 K{518.5, 0, 320.25, 0, 519.0, 240.5, 0, 0, 1};
  data::write_intrinsics_txt((dir / "K.txt").string(), K);
  fuzz("intrinsics_txt", slurp(dir / "K.txt"), dir, 5, generic_only, [&](const std::string& p, bool) {
    const data::Mat3 r = data::read_intrinsics(p);
    for (double x : r) CHECK(std::isfinite(x));
    CHECK(r[0] > 0);
    CHECK(r[4] > 0);
    CHECK(r[8] == 1);
  });
  data::RelativePoses P;
  P.to_prev = data::mat4_identity();
  P.to_next = data::mat4_identity();
  P.to_prev[3] = 0.25, P.to_next[11] = -0.125;
  data::write_pose_file((dir / "pose.txt").string(), P);
  fuzz("pose_txt", slurp(dir / "pose.txt"), dir, 6, generic_only, [&](const std::string& p, bool) {
    const data::RelativePoses r = data::read_pose_file(p);
    for (double x : r.to_prev) CHECK(std::isfinite(x));
    CHECK(r.to_prev[15] == 1);
    CHECK(r.to_next[15] == 1);
  });
  fs::remove_all(dir);
}

TEST_CASE("fuzz: path-list reader") {
  const fs::path dir = data::testing::temp_folder("fuzz_list");
  data::write_path_list((dir / "list.txt").string(),
                        {"data/seq_a/image/000001.png", "data/seq_a/image/000002.png", "data/seq_b/image/000001.png"});
  fuzz("path_list", slurp(dir / "list.txt"), dir, 7, generic_only, [&](const std::string& p, bool) {
    const data::PathList l = data::read_path_list(p);
    CHECK(!l.empty());
    for (const auto& e : l.paths) {
      CHECK(!e.empty());
      CHECK(e.find('\0') == std::string::npos);
      CHECK(e.find('\n') == std::string::npos);
      CHECK(e.front() != ' ');
      CHECK(e.back() != ' ');
    }
  });
  fs::remove_all(dir);
}
