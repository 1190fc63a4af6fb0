// glTF 2.0 meshes: JSON .gltf, or binary .glb when the input starts with the GLB magic "glTF". Beside
// it lies mesh.bin, the buffer of the seed external.gltf (a triangle, a morph target, its indices).
#include <array>

#include "fuzz_support.hpp"
#include "hmd/sim/mesh.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool buffer_written = [] {
    const std::array<float, 18> positions = {0, 0, 0, 0.01f, 0, 0, 0, 0.01f, 0, 0, 0.001f, 0, 0, 0.001f, 0, 0, 0.001f, 0};
    const std::array<std::uint16_t, 4> indices = {0, 1, 2, 0};
    std::string buffer(reinterpret_cast<const char*>(positions.data()), sizeof positions);
    buffer.append(reinterpret_cast<const char*>(indices.data()), sizeof indices);
    hmd::fuzz::write_input("in/gltf/mesh.bin", buffer);
    return true;
  }();
  (void)buffer_written;
  const std::string_view in = hmd::fuzz::bytes(data, size);
  const char* name = in.starts_with("glTF") ? "in/gltf/mesh.glb" : "in/gltf/mesh.gltf";
  return hmd::fuzz::run([&] { hmd::sim::load_gltf(hmd::fuzz::write_input(name, in), {{"blink", 0.5}}); });
}
