#pragma once
// GLSL programs built from shaders/*.glsl: the embedded table by default, a directory on disk in
// dev mode (edit a shader, restart, no rebuild). Variants are prepended #defines; `#include "x.glsl"`
// pulls in shared code (the one transfer-function definition). Each file gets a `#line n file_index`
// so compile errors name the stage, file and line.
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "core/result.hpp"
#include "gpu/gl_objects.hpp"

namespace fluocast::gpu {

struct ShaderStage {
  GLenum stage = GL_FRAGMENT_SHADER;  // GL_VERTEX_SHADER, GL_FRAGMENT_SHADER, GL_COMPUTE_SHADER
  std::string file;
};

struct ProgramDesc {
  std::vector<ShaderStage> stages;
  std::vector<std::string> defines;  // "NAME" or "NAME VALUE", prepended in order
  std::string key() const;
};

class ShaderProgram {
 public:
  explicit ShaderProgram(Program program) : program_(std::move(program)) {}
  GLuint id() const { return program_.id(); }
  // Uniform location, looked up once per name (-1 when the compiler removed it).
  GLint uniform(const char* name) const;

 private:
  // Heterogeneous lookup: finding a name does not build a std::string (no allocation per frame).
  struct NameHash {
    using is_transparent = void;
    std::size_t operator()(std::string_view name) const { return std::hash<std::string_view>{}(name); }
  };
  Program program_;
  mutable std::unordered_map<std::string, GLint, NameHash, std::equal_to<>> locations_;
};

class ShaderLibrary {
 public:
  explicit ShaderLibrary(std::string override_dir = {});

  // Raw text of one shader file: override dir first (when set and the file exists), else embedded.
  core::Result<std::string> read(const std::string& name) const;
  // The full source handed to the compiler; `files` receives the file of each #line index.
  core::Result<std::string> assemble(const ShaderStage& stage, const std::vector<std::string>& defines,
                                     std::vector<std::string>& files) const;
  // Compiles and links once per distinct desc; the pointer stays valid until clear().
  core::Result<const ShaderProgram*> program(const ProgramDesc& desc);
  void clear() { programs_.clear(); }
  std::size_t program_count() const { return programs_.size(); }

 private:
  core::Status append_file(const std::string& name, std::vector<std::string>& files, std::string& out, int depth) const;
  std::string override_dir_;
  std::map<std::string, std::unique_ptr<ShaderProgram>> programs_;
};

const char* stage_name(GLenum stage);

}  // namespace fluocast::gpu
