#pragma once
// The GLSL files of shaders/, embedded into the binary at build time (shaders/CMakeLists.txt).
#include <span>
#include <string_view>

namespace fluocast::shaders {

struct EmbeddedShader {
  std::string_view name;  // file name, e.g. "raycast.frag.glsl"
  std::string_view text;
};

std::span<const EmbeddedShader> embedded();

}  // namespace fluocast::shaders
