#include "gpu/shader_library.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <regex>
#include <sstream>

#include "shaders/embedded_shaders.hpp"

namespace fluocast::gpu {

const char* stage_name(GLenum stage) {
  switch (stage) {
    case GL_VERTEX_SHADER: return "vertex";
    case GL_FRAGMENT_SHADER: return "fragment";
    case GL_COMPUTE_SHADER: return "compute";
    default: return "shader";
  }
}

std::string ProgramDesc::key() const {
  std::string k;
  for (const auto& s : stages) k += std::to_string(s.stage) + ":" + s.file + ";";
  for (const auto& d : defines) k += "#" + d + ";";
  return k;
}

GLint ShaderProgram::uniform(const char* name) const {
  auto it = locations_.find(std::string_view(name));
  if (it != locations_.end()) return it->second;
  const GLint loc = glGetUniformLocation(program_.id(), name);
  locations_.emplace(name, loc);
  return loc;
}

ShaderLibrary::ShaderLibrary(std::string override_dir) : override_dir_(std::move(override_dir)) {}

core::Result<std::string> ShaderLibrary::read(const std::string& name) const {
  if (!override_dir_.empty()) {
    std::ifstream in(override_dir_ + "/" + name, std::ios::binary);
    if (in) {
      std::ostringstream s;
      s << in.rdbuf();
      return s.str();
    }
  }
  for (const auto& e : shaders::embedded()) {
    if (e.name == name) return std::string(e.text);
  }
  return core::make_error(core::ErrorCode::kNotFound, "shader file not found: " + name);
}

core::Status ShaderLibrary::append_file(const std::string& name, std::vector<std::string>& files, std::string& out,
                                        int depth) const {
  if (depth > 8) return core::make_error(core::ErrorCode::kInvalidArgument, "shader #include nesting too deep at " + name);
  auto text = read(name);
  if (!text) return text.error();
  const int index = static_cast<int>(files.size());
  files.push_back(name);
  out += "#line 1 " + std::to_string(index) + "\n";
  std::istringstream lines(*text);
  std::string line;
  int number = 0;
  static const std::regex include_re(R"re(^\s*#\s*include\s+"([^"]+)"\s*$)re");
  while (std::getline(lines, line)) {
    ++number;
    std::smatch m;
    if (std::regex_match(line, m, include_re)) {
      if (auto s = append_file(m[1].str(), files, out, depth + 1); !s) return s;
      out += "#line " + std::to_string(number + 1) + " " + std::to_string(index) + "\n";
      continue;
    }
    out += line;
    out += '\n';
  }
  return {};
}

core::Result<std::string> ShaderLibrary::assemble(const ShaderStage& stage, const std::vector<std::string>& defines,
                                                  std::vector<std::string>& files) const {
  std::string src = "#version 450 core\n";
  for (const auto& d : defines) src += "#define " + d + "\n";
  if (auto s = append_file(stage.file, files, src, 0); !s) return s.error();
  return src;
}

namespace {

// Rewrites driver log lines "0:12(5): error" (Mesa) or "0(12) : error" (NVIDIA) as "file:12: error".
std::string annotate_log(const std::string& log, const std::vector<std::string>& files) {
  static const std::regex mesa_re(R"re(^(\d+):(\d+)\((\d+)\):\s*(.*)$)re");
  static const std::regex nv_re(R"re(^(\d+)\((\d+)\)\s*:\s*(.*)$)re");
  std::istringstream in(log);
  std::string line;
  std::string out;
  while (std::getline(in, line)) {
    std::smatch m;
    std::size_t file_index = 0;
    std::string line_no;
    std::string rest;
    if (std::regex_match(line, m, mesa_re)) {
      file_index = std::stoul(m[1].str());
      line_no = m[2].str();
      rest = m[4].str();
    } else if (std::regex_match(line, m, nv_re)) {
      file_index = std::stoul(m[1].str());
      line_no = m[2].str();
      rest = m[3].str();
    } else {
      if (!line.empty()) out += line + "\n";
      continue;
    }
    const std::string file = file_index < files.size() ? files[file_index] : "?";
    out += file + ":" + line_no + ": " + rest + "\n";
  }
  return out;
}

std::string shader_log(GLuint shader) {
  GLint len = 0;
  glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &len);
  std::string log(static_cast<std::size_t>(std::max(len, 1)), '\0');
  glGetShaderInfoLog(shader, len, nullptr, log.data());
  log.resize(std::strlen(log.c_str()));
  return log;
}

}  // namespace

core::Result<const ShaderProgram*> ShaderLibrary::program(const ProgramDesc& desc) {
  const std::string key = desc.key();
  if (auto it = programs_.find(key); it != programs_.end()) return it->second.get();

  std::vector<Shader> shaders;
  for (const auto& stage : desc.stages) {
    std::vector<std::string> files;
    auto src = assemble(stage, desc.defines, files);
    if (!src) return src.error();
    Shader shader = Shader::create(stage.stage);
    const char* text = src->c_str();
    glShaderSource(shader.id(), 1, &text, nullptr);
    glCompileShader(shader.id());
    GLint ok = GL_FALSE;
    glGetShaderiv(shader.id(), GL_COMPILE_STATUS, &ok);
    if (ok != GL_TRUE) {
      return core::make_error(core::ErrorCode::kGpu, std::string(stage_name(stage.stage)) + " shader " + stage.file +
                                                          " failed to compile:\n" + annotate_log(shader_log(shader.id()), files));
    }
    shaders.push_back(std::move(shader));
  }
  Program program = Program::create();
  for (const auto& s : shaders) glAttachShader(program.id(), s.id());
  glLinkProgram(program.id());
  for (const auto& s : shaders) glDetachShader(program.id(), s.id());
  GLint linked = GL_FALSE;
  glGetProgramiv(program.id(), GL_LINK_STATUS, &linked);
  if (linked != GL_TRUE) {
    GLint len = 0;
    glGetProgramiv(program.id(), GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<std::size_t>(std::max(len, 1)), '\0');
    glGetProgramInfoLog(program.id(), len, nullptr, log.data());
    std::string names;
    for (const auto& s : desc.stages) names += (names.empty() ? "" : " + ") + s.file;
    return core::make_error(core::ErrorCode::kGpu, "program " + names + " failed to link:\n" + log);
  }
  auto owned = std::make_unique<ShaderProgram>(std::move(program));
  const ShaderProgram* raw = owned.get();
  programs_.emplace(key, std::move(owned));
  return raw;
}

}  // namespace fluocast::gpu
