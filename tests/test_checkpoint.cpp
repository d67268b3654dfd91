// Checkpoint files (model/checkpoint.h, docs/checkpoint-format.md): round trip of a real network with
// Adam state and metadata, and clear errors for truncation, a flipped byte, a wrong shape, a missing
// tensor and a non-checkpoint file.
#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "data_fixture.h"
#include "engine/crc32.h"
#include "engine/adam.h"
#include "engine/ops.h"
#include "model/checkpoint.h"
#include "model/depth_net.h"
#include "model/posenet.h"

using namespace mondi;
using namespace mondi::model;

namespace {

std::string tmp_path(const std::string& name) {
  static const data::testing::ScratchFolder dir("test_checkpoint");
  return (dir.path / name).string();
}

std::string read_all(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

void write_all(const std::string& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary);
  f.write(s.data(), std::streamsize(s.size()));
}

DepthNetConfig small_config() {
  DepthNetConfig c = DepthNetConfig::student(Dataset::KITTI);
  c.image_filters = {4, 4, 5, 6, 6};
  c.depth_filters = {2, 3, 3, 4, 4};
  c.fused_filters = {4, 4, 5, 6, 6};
  c.decoder_filters = {5, 4, 4, 3, 2};
  return c;
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("crc32: the IEEE check value, and the 8-byte fold agrees with the bitwise definition") {
  CHECK(crc32("123456789", 9) == 0xCBF43926u);
  CHECK(crc32("", 0) == 0u);
  auto bitwise = [](const uint8_t* p, size_t n) {
    uint32_t c = ~0u;
    for (size_t i = 0; i < n; ++i) {
      c ^= p[i];
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    return ~c;
  };
  std::vector<uint8_t> buf(1000);
  for (size_t i = 0; i < buf.size(); ++i) buf[i] = uint8_t((i * 2654435761u) >> 13);
  for (size_t n : {1, 7, 8, 9, 63, 64, 65, 999}) {
    INFO("n = " << n);
    CHECK(crc32(buf.data() + 1, n) == bitwise(buf.data() + 1, n));  // unaligned start
    CHECK(crc32(buf.data() + 1 + n / 3, n - n / 3, crc32(buf.data() + 1, n / 3)) == bitwise(buf.data() + 1, n));
  }
}

TEST_CASE("round trip: parameters, buffers, Adam state, configuration, step") {
  DepthNet net(small_config(), 3);
  PoseNet pose({}, 4);
  Adam adam(net.params());
  net.params().grads().fill(0.25);
  adam.step();
  adam.step();
  Checkpoint c;
  for (auto& [k, v] : net.config().to_kv()) c.meta["depth_net." + k] = v;
  c.meta["step"] = "1234";
  c.meta["rng.seed"] = "42";
  add_params(c, "depth.", net.params());
  add_params(c, "pose.", pose.params());
  c.add("adam_depth.m", adam.m());
  c.add("adam_depth.v", adam.v());
  c.meta["adam_depth.steps"] = std::to_string(adam.steps());
  const std::string p = tmp_path("round.mondi");
  save_checkpoint(p, c);
  CHECK_FALSE(std::filesystem::exists(p + ".tmp" + std::to_string(::getpid())));

  Checkpoint r = load_checkpoint(p);
  CHECK(r.meta == c.meta);
  REQUIRE(r.tensors.size() == c.tensors.size());
  for (std::size_t i = 0; i < c.tensors.size(); ++i) {
    CHECK(r.tensors[i].first == c.tensors[i].first);
    CHECK(r.tensors[i].second.shape() == c.tensors[i].second.shape());
    CHECK(r.tensors[i].second.to_vector() == c.tensors[i].second.to_vector());
  }
  std::map<std::string, std::string> kv;
  for (auto& [k, v] : r.meta)
    if (k.rfind("depth_net.", 0) == 0) kv[k.substr(10)] = v;
  DepthNet net2(DepthNetConfig::from_kv(kv, DepthNetConfig{}), 99);
  load_params(r, "depth.", net2.params(), p);
  CHECK(net2.params().values().to_vector() == net.params().values().to_vector());
  PoseNet pose2({}, 5);
  load_params(r, "pose.", pose2.params(), p);
  CHECK(pose2.params().values().to_vector() == pose.params().values().to_vector());
  Adam adam2(net2.params());
  adam2.m().copy_from(r.get("adam_depth.m"));
  adam2.v().copy_from(r.get("adam_depth.v"));
  adam2.set_steps(std::stoll(r.meta_or("adam_depth.steps", "0")));
  CHECK(adam2.steps() == 2);
  CHECK(adam2.m().to_vector() == adam.m().to_vector());
}

TEST_CASE("corrupted and truncated files fail with errors naming the file and the tensor") {
  DepthNet net(small_config(), 3);
  Checkpoint c;
  c.meta["step"] = "7";
  add_params(c, "depth.", net.params());
  const std::string p = tmp_path("good.mondi");
  save_checkpoint(p, c);
  const std::string good = read_all(p);

  SUBCASE("truncated") {
    const std::string q = tmp_path("truncated.mondi");
    write_all(q, good.substr(0, good.size() / 2));
    std::string e = error_of([&] { load_checkpoint(q); });
    INFO(e);
    CHECK(e.find(q) != std::string::npos);
    CHECK(e.find("truncated") != std::string::npos);
    CHECK(e.find("depth.") != std::string::npos);  // names the tensor being read
    write_all(q, good.substr(0, good.size() - 3));
    e = error_of([&] { load_checkpoint(q); });
    CHECK(e.find("trailer") != std::string::npos);
  }
  SUBCASE("flipped byte in tensor data -> CRC error naming the tensor") {
    const std::string name = "depth.decoder.output0.conv.weight";
    std::string bad = good;
    std::size_t at = bad.find(name);
    REQUIRE(at != std::string::npos);
    bad[at + name.size() + 2 + 4 * 8 + 8 + 4 + 5] ^= 0x10;  // dtype, rank, 4 dims, size, crc, then data
    const std::string q = tmp_path("flipped.mondi");
    write_all(q, bad);
    std::string e = error_of([&] { load_checkpoint(q); });
    INFO(e);
    CHECK(e.find("CRC") != std::string::npos);
    CHECK(e.find(name) != std::string::npos);
    CHECK(e.find(q) != std::string::npos);
  }
  SUBCASE("flipped byte in metadata -> trailer error") {
    std::string bad = good;
    bad[8 + 4 + 4 + 4 + 1] ^= 0x01;
    const std::string q = tmp_path("flipped-meta.mondi");
    write_all(q, bad);
    CHECK(error_of([&] { load_checkpoint(q); }).find("trailer") != std::string::npos);
  }
  SUBCASE("not a checkpoint") {
    const std::string q = tmp_path("junk.mondi");
    write_all(q, "hello world, definitely not a checkpoint");
    CHECK(error_of([&] { load_checkpoint(q); }).find("magic") != std::string::npos);
    CHECK(error_of([&] { load_checkpoint(tmp_path("does-not-exist.mondi")); }).find("file not found") != std::string::npos);
  }
  SUBCASE("wrong shape and missing tensor") {
    DepthNetConfig other = small_config();
    other.decoder_filters = {5, 4, 4, 3, 3};
    DepthNet net2(other, 3);
    std::string e = error_of([&] { load_params(load_checkpoint(p), "depth.", net2.params(), p); });
    INFO(e);
    CHECK(e.find("shape") != std::string::npos);
    CHECK(e.find("decoder.deconv0") != std::string::npos);
    CHECK(e.find(p) != std::string::npos);
    PoseNet pose;
    e = error_of([&] { load_params(load_checkpoint(p), "pose.", pose.params(), p); });
    CHECK(e.find("missing tensor 'pose.encoder.conv1.conv.weight'") != std::string::npos);
  }
}
