// PGM/PPM reading (engine/pnm.h) through the container-agnostic readers (engine/image_file.h):
// values against hand-written files and against the same maps stored as PNG, ASCII and binary
// variants, maxval rescaling, and a named error for every malformed header or raster.
#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "data_fixture.h"
#include "engine/image_file.h"
#include "engine/png.h"
#include "engine/pnm.h"
#include "train/data/formats.h"

using namespace mondi;
namespace fs = std::filesystem;
using data::testing::error_of;

namespace {

void spit(const fs::path& p, const std::string& b) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(b.data(), std::streamsize(b.size()));
}

// Binary PGM (P5) or PPM (P6) of the given samples, 16-bit (big-endian) when maxval > 255.
std::string binary_pnm(char kind, int W, int H, int maxval, const std::vector<int>& samples) {
  std::string b = std::string("P") + kind + "\n# a comment line\n" + std::to_string(W) + " " + std::to_string(H) +
                  "\n" + std::to_string(maxval) + "\n";
  for (int s : samples) {
    if (maxval > 255) b += char(s >> 8);
    b += char(s & 0xFF);
  }
  return b;
}

}  // namespace

TEST_CASE("pnm: a 16-bit PGM depth map reads like the same map stored as a 16-bit PNG") {
  const fs::path dir = data::testing::temp_folder("pnm_depth");
  const int W = 4, H = 3;
  std::vector<int> v;
  for (int i = 0; i < W * H; ++i) v.push_back(5000 * i + 7);
  v[5] = 0, v[11] = 65535;
  spit(dir / "d.pgm", binary_pnm('5', W, H, 65535, v));
  Image16 png{H, W, {}};
  for (int s : v) png.px.push_back(uint16_t(s));
  write_png16((dir / "d.png").string(), png);

  CHECK(image_is_16bit((dir / "d.pgm").string()));
  const Tensor a = read_depth_image((dir / "d.pgm").string(), 5000.0);
  const Tensor b = read_depth_image((dir / "d.png").string(), 5000.0);
  REQUIRE(a.shape() == std::vector<int64_t>{H, W});
  CHECK(a.to_vector() == b.to_vector());
  CHECK(a.data<float>()[1] == float(5007.0 / 5000.0));
  CHECK(a.data<float>()[5] == 0.0f);
  CHECK(a.data<float>()[11] == float(65535.0 / 5000.0));
  // The same samples as ASCII (P2), with comments between the numbers and a smaller maxval.
  std::string ascii = "P2 4 # width\n3\n65535\n";
  for (int s : v) ascii += std::to_string(s) + (s % 2 ? "\n" : "  # c\n");
  spit(dir / "a.pgm", ascii);
  CHECK(read_depth_image((dir / "a.pgm").string(), 5000.0).to_vector() == a.to_vector());
  // Depth files keep their codes whatever maxval says (no rescaling of 16-bit maps).
  spit(dir / "m.pgm", binary_pnm('5', 2, 1, 1000, {999, 300}));
  const Tensor m = read_depth_image((dir / "m.pgm").string(), 1.0);
  CHECK(m.data<float>()[0] == 999.0f);
  CHECK(m.data<float>()[1] == 300.0f);
  fs::remove_all(dir);
}

TEST_CASE("pnm: PPM images read like PNGs; grey, alpha and luma conversions match the PNG reader") {
  const fs::path dir = data::testing::temp_folder("pnm_rgb");
  const int W = 3, H = 2;
  std::vector<int> rgb;
  for (int i = 0; i < W * H * 3; ++i) rgb.push_back((i * 37 + 11) % 256);
  spit(dir / "i.ppm", binary_pnm('6', W, H, 255, rgb));
  Image8 png{H, W, 3, {}};
  for (int s : rgb) png.px.push_back(uint8_t(s));
  write_png8((dir / "i.png").string(), png);
  CHECK_FALSE(image_is_16bit((dir / "i.ppm").string()));
  CHECK(read_rgb_image((dir / "i.ppm").string()).to_vector() == read_rgb_image((dir / "i.png").string()).to_vector());
  for (int c = 1; c <= 4; ++c) {
    CAPTURE(c);
    CHECK(read_image8((dir / "i.ppm").string(), c).px == read_image8((dir / "i.png").string(), c).px);
  }
  // A PGM as an RGB image replicates the grey level; the RGB data as a PNG triplet reader input works.
  spit(dir / "g.pgm", binary_pnm('5', 2, 1, 255, {10, 200}));
  CHECK(read_image8((dir / "g.pgm").string(), 3).px == std::vector<uint8_t>{10, 10, 10, 200, 200, 200});
  // 8-bit intensities with maxval 15 are rescaled: round(v·255/15) = 17·v.
  spit(dir / "s.pgm", binary_pnm('5', 3, 1, 15, {0, 7, 15}));
  CHECK(read_image8((dir / "s.pgm").string(), 1).px == std::vector<uint8_t>{0, 119, 255});
  spit(dir / "s3.pgm", binary_pnm('5', 2, 1, 2, {1, 2}));
  CHECK(read_image8((dir / "s3.pgm").string(), 1).px == std::vector<uint8_t>{128, 255});  // 127.5 rounds up
  // ASCII PPM (P3).
  spit(dir / "a.ppm", "P3\n1 1\n255\n1 2 3\n");
  CHECK(read_image8((dir / "a.ppm").string(), 3).px == std::vector<uint8_t>{1, 2, 3});
  // The project's own readers take them: a validity map from an 8-bit PGM.
  spit(dir / "v.pgm", binary_pnm('5', 2, 1, 255, {0, 1}));
  CHECK(data::read_validity((dir / "v.pgm").string()).to_vector() == std::vector<double>{0, 1});
  fs::remove_all(dir);
}

TEST_CASE("pnm: every malformed file is refused with a message naming the file and the fault") {
  const fs::path dir = data::testing::temp_folder("pnm_bad");
  struct Case {
    const char* name;
    std::string bytes;
    const char* message;
    bool depth;  // read as a 16-bit depth map (else as an 8-bit RGB image)
  };
  const std::vector<Case> cases = {
      {"trunc.pgm", binary_pnm('5', 4, 4, 65535, std::vector<int>(15, 1)), "truncated: the raster needs 32 bytes", true},
      {"extra.pgm", binary_pnm('5', 2, 1, 65535, {1, 2, 3}), "2 bytes after the raster", true},
      {"over.pgm", binary_pnm('5', 2, 1, 1000, {1, 1001}), "sample 1 is 1001, above maxval 1000", true},
      {"eight.pgm", binary_pnm('5', 2, 1, 255, {1, 2}), "expected a 16-bit single-channel PGM, got an 8-bit PGM", true},
      {"rgb16.ppm", binary_pnm('6', 1, 1, 65535, {1, 2, 3}), "expected a 16-bit single-channel PGM, got a 16-bit PPM", true},
      {"deep.ppm", binary_pnm('6', 1, 1, 65535, {1, 2, 3}), "expected an 8-bit image, got a 16-bit PPM", false},
      {"pbm.pbm", "P4\n8 1\n\xff", "PBM bitmaps (P4) are not supported", false},
      {"pam.pam", "P7\nWIDTH 1\n", "PAM files (P7) are not supported", false},
      {"zero.pgm", "P5\n0 4\n255\n", "image size 0x4 outside", true},
      {"wide.pgm", "P5\n20000 1\n255\n", "width exceeds 16384", true},
      {"huge.pgm", "P5\n16384 16384\n65535\n", "image size 16384x16384 outside", true},
      {"maxval0.pgm", "P5\n1 1\n0\n\x00", "maxval 0", true},
      {"maxval.pgm", "P5\n1 1\n70000\n", "maxval exceeds 65535", true},
      {"word.pgm", "P5\nten 1\n255\n", "expected a number for width", true},
      {"glued.pgm", "P2\n1 1\n300\n12x\n", "unexpected character after sample 0", true},
      {"short.pgm", "P2\n2 1\n300\n5\n", "truncated: no sample 1", true},
      {"more.pgm", "P2\n1 1\n300\n5 6\n", "data after the last sample", true},
      {"nohdr.pgm", "P5\n1 1\n", "truncated: no maxval", true},
      {"jpeg.png", "\xff\xd8\xff\xe0 JFIF", "not a PNG, PGM or PPM file", false},
  };
  for (const auto& c : cases) {
    const std::string name = c.name;
    CAPTURE(name);
    const std::string p = (dir / c.name).string();
    spit(p, c.bytes);
    const std::string e = error_of([&] {
      if (c.depth) read_depth_image(p);
      else read_rgb_image(p);
    });
    CHECK(e.find(p) != std::string::npos);
    CHECK_MESSAGE(e.find(c.message) != std::string::npos, e);
  }
  fs::remove_all(dir);
}
