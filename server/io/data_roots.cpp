#include "io/data_roots.hpp"

#include <algorithm>
#include <system_error>

#include "io/text_utils.hpp"

namespace fluocast::io {

namespace fs = std::filesystem;

namespace {

bool inside(const fs::path& root, const fs::path& candidate) {
  auto r = root.begin(), c = candidate.begin();
  for (; r != root.end(); ++r, ++c) {
    if (c == candidate.end() || *r != *c) return false;
  }
  return true;
}

core::Error refused(const std::string& what) { return core::make_error(core::ErrorCode::kPermissionDenied, what); }

}  // namespace

bool has_dataset_extension(const fs::path& path) {
  const std::string ext = to_lower(path.extension().string());
  return ext == ".tif" || ext == ".tiff" || ext == ".lsm" || ext == ".oib" || ext == ".oif" || ext == ".nrrd";
}

core::Result<DataRoots> DataRoots::create(const std::vector<fs::path>& roots) {
  DataRoots out;
  for (const auto& root : roots) {
    std::error_code ec;
    const fs::path canonical = fs::canonical(root, ec);
    if (ec || !fs::is_directory(canonical, ec)) {
      return core::make_error(core::ErrorCode::kNotFound, "data root " + root.filename().string() + " is not a folder");
    }
    out.roots_.push_back(canonical);
  }
  if (out.roots_.empty()) return core::make_error(core::ErrorCode::kInvalidArgument, "no data root given");
  return out;
}

core::Result<fs::path> DataRoots::resolve(std::string_view relative) const {
  if (relative.empty()) return refused("empty dataset path");
  if (relative.find('\0') != std::string_view::npos || relative.find('\\') != std::string_view::npos) {
    return refused("dataset path has forbidden characters");
  }
  const fs::path rel{std::string(relative)};
  if (rel.is_absolute() || relative.front() == '/') return refused("dataset paths are relative to a data root");
  for (const auto& part : rel) {
    if (part == "..") return refused("dataset path may not contain ..");
  }
  for (const auto& root : roots_) {
    std::error_code ec;
    const fs::path candidate = fs::canonical(root / rel, ec);
    if (ec) continue;
    if (!inside(root, candidate)) return refused("dataset path leads outside the data root");
    return candidate;
  }
  return core::make_error(core::ErrorCode::kNotFound, "no dataset " + rel.generic_string() + " under the data roots");
}

std::vector<DatasetListing> DataRoots::list(std::size_t max_entries, int max_depth) const {
  std::vector<DatasetListing> out;
  for (std::size_t r = 0; r < roots_.size() && out.size() < max_entries; ++r) {
    const fs::path& root = roots_[r];
    // Breadth-first over folders; symlinks are listed only when they stay inside the root.
    std::vector<std::pair<fs::path, int>> folders{{root, 0}};
    for (std::size_t f = 0; f < folders.size() && out.size() < max_entries; ++f) {
      const auto [folder, depth] = folders[f];
      std::vector<fs::path> files, subfolders;
      std::error_code ec;
      for (const auto& entry : fs::directory_iterator(folder, fs::directory_options::skip_permission_denied, ec)) {
        const std::string name = entry.path().filename().string();
        if (name.empty() || name[0] == '.') continue;
        std::error_code ec2;
        const fs::path target = fs::canonical(entry.path(), ec2);
        if (ec2 || !inside(root, target)) continue;
        if (fs::is_directory(target, ec2)) {
          // OIF data folders belong to their .oif file.
          if (to_lower(name).ends_with(".oif.files")) continue;
          subfolders.push_back(entry.path());
        } else if (has_dataset_extension(entry.path())) {
          files.push_back(entry.path());
        }
      }
      const auto natural = [](const fs::path& a, const fs::path& b) {
        return natural_less(a.filename().string(), b.filename().string());
      };
      std::sort(files.begin(), files.end(), natural);
      std::sort(subfolders.begin(), subfolders.end(), natural);
      const auto relative = [&](const fs::path& p) { return p.lexically_relative(root).generic_string(); };
      if (files.size() >= 2 && folder != root) {
        out.push_back({static_cast<int>(r), relative(folder), true});
      } else {
        for (const auto& file : files) {
          if (out.size() >= max_entries) break;
          out.push_back({static_cast<int>(r), relative(file), false});
        }
      }
      if (depth < max_depth) {
        for (auto& sub : subfolders) folders.emplace_back(std::move(sub), depth + 1);
      }
    }
  }
  return out;
}

}  // namespace fluocast::io
