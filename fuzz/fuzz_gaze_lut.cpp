// Gaze LUT files (docs/lut-format.md). The target stores the right CRC-32 before decoding, so that
// the fuzzer reaches the checks behind the checksum; a decoded table is indexed, queried and exported.
#include <string>

#include "fuzz_support.hpp"
#include "hmd/gaze_lut/gaze_lut.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string bytes(hmd::fuzz::bytes(data, size));
  if (bytes.size() >= 16) {
    const std::uint32_t sum = hmd::gaze_lut::crc32(bytes.data() + 16, bytes.size() - 16);
    for (int i = 0; i < 4; ++i) bytes[12 + i] = static_cast<char>((sum >> (8 * i)) & 0xFFu);
  }
  return hmd::fuzz::run([&] {
    hmd::gaze_lut::GazeLut lut = hmd::gaze_lut::decode_gaze_lut(bytes, "fuzz.lut");
    (void)hmd::gaze_lut::gaze_lut_csv(lut);
    const hmd::gaze_lut::GazeLutIndex index(std::move(lut));
    const auto& camera = index.lut().camera_px;
    for (const Eigen::Vector2d p : {Eigen::Vector2d(camera[0] / 2.0, camera[1] / 2.0), Eigen::Vector2d(-5.0, 1e6)})
      (void)index.query(p);
  });
}
