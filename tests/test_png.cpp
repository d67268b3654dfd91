#include <doctest/doctest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <unistd.h>

#include "engine/image_file.h"
#include "engine/png.h"
#include "engine/rng.h"

using namespace mondi;
namespace fs = std::filesystem;

namespace {

fs::path tmp_dir() {
  fs::path d = fs::temp_directory_path() / ("mondi_test_png_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

std::vector<uint8_t> slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

void spit(const fs::path& p, const std::vector<uint8_t>& b) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), std::streamsize(b.size()));
}

}  // namespace

TEST_CASE("8-bit PNG round trip is exact for 1, 3 and 4 channels") {
  auto dir = tmp_dir();
  Rng rng(7, stream_id("test_png8"));
  for (int C : {1, 3, 4}) {
    Image8 img;
    img.H = 7, img.W = 9, img.C = C;
    img.px.resize(std::size_t(7) * 9 * C);
    for (std::size_t i = 0; i < img.px.size(); ++i) img.px[i] = uint8_t(rng.below(i + 1000 * C, 256));
    auto p = (dir / ("rt8_" + std::to_string(C) + ".png")).string();
    write_png8(p, img);
    CHECK_FALSE(png_is_16bit(p));
    Image8 back = read_png8(p, C);
    CHECK(back.H == 7);
    CHECK(back.W == 9);
    CHECK(back.C == C);
    CHECK(back.px == img.px);
  }
  // Grey is expanded to RGB by replication.
  Image8 g = read_png8((dir / "rt8_1.png").string(), 3);
  Image8 g1 = read_png8((dir / "rt8_1.png").string(), 1);
  REQUIRE(g.C == 3);
  for (std::size_t i = 0; i < g1.px.size(); ++i) {
    CHECK(g.px[3 * i] == g1.px[i]);
    CHECK(g.px[3 * i + 2] == g1.px[i]);
  }
  fs::remove_all(dir);
}

TEST_CASE("16-bit PNG round trip is exact, including extreme values and odd sizes") {
  auto dir = tmp_dir();
  Rng rng(11, stream_id("test_png16"));
  for (auto [H, W] : {std::pair{1, 1}, std::pair{7, 9}, std::pair{33, 17}, std::pair{64, 80}}) {
    Image16 img;
    img.H = H, img.W = W;
    img.px.resize(std::size_t(H) * W);
    for (std::size_t i = 0; i < img.px.size(); ++i) {
      uint64_t r = rng.below(i + 7919 * H, 4);
      // Mix of noise, smooth ramps (exercise the Sub/Up filters) and the extremes.
      img.px[i] = r == 0 ? uint16_t(rng.below(i + 1 + 7919 * H * W, 65536))
                  : r == 1 ? uint16_t(i * 37)
                  : r == 2 ? uint16_t(65535)
                           : uint16_t(0);
    }
    auto p = (dir / "rt16.png").string();
    write_png16(p, img);
    CHECK(png_is_16bit(p));
    Image16 back = read_png16(p);
    CHECK(back.H == H);
    CHECK(back.W == W);
    CHECK(back.px == img.px);
  }
  // The temporary file of the atomic write is gone.
  int n = 0;
  for (auto& e : fs::directory_iterator(dir)) n += e.path().string().find(".tmp.") != std::string::npos;
  CHECK(n == 0);
  fs::remove_all(dir);
}

TEST_CASE("depth PNG stores floor(d*256) and reads value/256") {
  auto dir = tmp_dir();
  auto p = (dir / "depth.png").string();
  std::vector<float> d = {0.0f, 1.0f, 1.00390625f, 1.0039f, 2.5f, 255.99609375f, 300.0f, -1.0f, 0.001f, 10.123f};
  Tensor t = Tensor::from({2, 5}, d);
  write_depth_png(p, t);
  Image16 raw = read_png16(p);
  std::vector<uint16_t> want = {0, 256, 257, 256, 640, 65535, 65535, 0, 0, uint16_t(std::floor(10.123f * 256.0))};
  CHECK(raw.px == want);
  Tensor back = read_depth_image(p);
  REQUIRE(back.shape() == Shape{2, 5});
  for (int i = 0; i < 10; ++i) CHECK(back.data<float>()[i] == float(want[i] / 256.0));
  // Quantised values survive a second round trip exactly.
  write_depth_png(p, back);
  Tensor again = read_depth_image(p);
  for (int i = 0; i < 10; ++i) CHECK(again.data<float>()[i] == back.data<float>()[i]);
  // Other scales (TUM uses 5000).
  Tensor s = read_depth_image(p, 5000.0);
  CHECK(s.data<float>()[1] == doctest::Approx(256.0 / 5000.0));
  fs::remove_all(dir);
}

TEST_CASE("RGB tensor reader gives integral floats in [0,255]") {
  auto dir = tmp_dir();
  Image8 img;
  img.H = 2, img.W = 3, img.C = 3;
  for (int i = 0; i < 18; ++i) img.px.push_back(uint8_t(i * 15));
  auto p = (dir / "rgb.png").string();
  write_png8(p, img);
  Tensor t = read_rgb_image(p);
  REQUIRE(t.shape() == Shape{2, 3, 3});
  for (int i = 0; i < 18; ++i) CHECK(t.data<float>()[i] == float(i * 15));
  CHECK(t.at({1, 2, 0}) == 15.0 * 15);
  fs::remove_all(dir);
}

TEST_CASE("missing, corrupt, truncated and wrong-depth files give errors naming the file") {
  auto dir = tmp_dir();
  auto missing = (dir / "nope.png").string();
  std::string e = error_of([&] { read_png8(missing); });
  CHECK(e.find(missing) != std::string::npos);
  CHECK(e.find("not found") != std::string::npos);

  auto junk = (dir / "junk.png").string();
  spit(junk, {'h', 'e', 'l', 'l', 'o', ' ', 'w', 'o', 'r', 'l', 'd'});
  e = error_of([&] { read_png16(junk); });
  CHECK(e.find(junk) != std::string::npos);
  CHECK(e.find("not a PNG") != std::string::npos);

  Image16 img;
  img.H = 40, img.W = 50;
  for (int i = 0; i < 2000; ++i) img.px.push_back(uint16_t(i * 31));
  auto good = (dir / "good16.png").string();
  write_png16(good, img);
  auto bytes = slurp(good);

  auto trunc = (dir / "trunc.png").string();
  spit(trunc, std::vector<uint8_t>(bytes.begin(), bytes.begin() + std::ptrdiff_t(bytes.size() / 2)));
  e = error_of([&] { read_png16(trunc); });
  CHECK(e.find(trunc) != std::string::npos);
  CHECK(e.find("truncated") != std::string::npos);

  auto flipped = (dir / "flipped.png").string();
  auto bad = bytes;
  for (std::size_t i = 45; i < bad.size() - 20; i += 7) bad[i] ^= 0x5A;  // damage the IDAT payload
  spit(flipped, bad);
  e = error_of([&] { read_png16(flipped); });
  CHECK(e.find(flipped) != std::string::npos);

  auto header_only = (dir / "header_only.png").string();
  spit(header_only, std::vector<uint8_t>(bytes.begin(), bytes.begin() + 12));
  e = error_of([&] { read_png16(header_only); });
  CHECK(e.find(header_only) != std::string::npos);

  Image8 rgb;
  rgb.H = 4, rgb.W = 4, rgb.C = 3;
  rgb.px.assign(48, 100);
  auto p8 = (dir / "eight.png").string();
  write_png8(p8, rgb);
  e = error_of([&] { read_depth_image(p8); });
  CHECK(e.find(p8) != std::string::npos);
  CHECK(e.find("expected a 16-bit single-channel PNG, got 8-bit with 3 channels") != std::string::npos);
  e = error_of([&] { read_png8(good); });
  CHECK(e.find(good) != std::string::npos);
  CHECK(e.find("16-bit") != std::string::npos);

  e = error_of([&] { write_png16((dir / "no_such_dir" / "x.png").string(), img); });
  CHECK(e.find("no_such_dir") != std::string::npos);
  Image16 wrong;
  wrong.H = 3, wrong.W = 3;
  CHECK_THROWS_AS(write_png16((dir / "w.png").string(), wrong), std::invalid_argument);
  fs::remove_all(dir);
}
