#pragma once
// The folders datasets may be loaded from (`serve --data-root DIR`, repeatable). Clients name
// datasets by root-relative paths; resolve() refuses anything that ends up outside every root
// (absolute paths, "..", symlinks pointing elsewhere). list() finds what can be opened.
#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.hpp"

namespace fluocast::io {

struct DatasetListing {
  int root = 0;               // index into roots()
  std::string relative_path;  // generic ('/') separators, as clients send it back
  bool folder = false;        // a folder of sections or timepoints
};

class DataRoots {
 public:
  // Each root must be an existing directory; stored canonical (symlinks resolved).
  static core::Result<DataRoots> create(const std::vector<std::filesystem::path>& roots);

  const std::vector<std::filesystem::path>& roots() const { return roots_; }
  // The canonical path of `relative` under the first root that holds it.
  core::Result<std::filesystem::path> resolve(std::string_view relative) const;
  // Files in supported formats and folders holding two or more of them (listed as one dataset,
  // not file by file), up to `max_depth` levels and `max_entries` results, in natural order.
  std::vector<DatasetListing> list(std::size_t max_entries = 10000, int max_depth = 4) const;

 private:
  std::vector<std::filesystem::path> roots_;
};

// True for the extensions open_dataset() reads (.tif .tiff .lsm .oib .oif .nrrd).
bool has_dataset_extension(const std::filesystem::path& path);

}  // namespace fluocast::io
