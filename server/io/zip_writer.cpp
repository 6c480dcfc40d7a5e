#include "io/zip_writer.hpp"

#include <zlib.h>

#include <ctime>
#include <limits>

namespace fluocast::io {

namespace {

constexpr std::uint32_t kLocalHeader = 0x04034b50;
constexpr std::uint32_t kCentralHeader = 0x02014b50;
constexpr std::uint32_t kEndOfCentral = 0x06054b50;
constexpr std::uint16_t kVersion = 20;       // 2.0: deflate
constexpr std::uint16_t kUtf8Names = 0x0800;  // general purpose bit 11
constexpr std::uint64_t kMaxOffset = std::numeric_limits<std::uint32_t>::max();

core::Error io_error(std::string message) { return core::make_error(core::ErrorCode::kIo, std::move(message)); }

void put16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_name(std::vector<std::uint8_t>& out, std::string_view name) { out.insert(out.end(), name.begin(), name.end()); }

bool valid_name(std::string_view name) {
  if (name.empty() || name.size() > 1024 || name.front() == '/' || name.find('\\') != std::string_view::npos) return false;
  std::size_t start = 0;
  while (start <= name.size()) {
    const std::size_t end = std::min(name.find('/', start), name.size());
    const std::string_view part = name.substr(start, end - start);
    if (part.empty() || part == "." || part == "..") return false;
    start = end + 1;
  }
  for (unsigned char c : name) {
    if (c < 0x20) return false;
  }
  return true;
}

core::Result<std::vector<std::uint8_t>> deflate_raw(std::span<const std::uint8_t> data) {
  z_stream z{};
  if (deflateInit2(&z, Z_DEFAULT_COMPRESSION, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
    return io_error("zlib deflateInit2 failed");
  }
  std::vector<std::uint8_t> out(deflateBound(&z, static_cast<uLong>(data.size())));
  z.next_in = const_cast<Bytef*>(data.data());
  z.avail_in = static_cast<uInt>(data.size());
  z.next_out = out.data();
  z.avail_out = static_cast<uInt>(out.size());
  const int rc = deflate(&z, Z_FINISH);
  const std::size_t produced = out.size() - z.avail_out;
  deflateEnd(&z);
  if (rc != Z_STREAM_END) return io_error("zlib deflate failed");
  out.resize(produced);
  return out;
}

}  // namespace

ZipWriter::ZipWriter(std::unique_ptr<std::FILE, FileCloser> file, std::filesystem::path path)
    : file_(std::move(file)), path_(std::move(path)) {
  const std::time_t now = std::time(nullptr);
  std::tm local{};
  localtime_r(&now, &local);
  const int year = std::max(local.tm_year + 1900, 1980);
  dos_time_ = static_cast<std::uint16_t>((local.tm_hour << 11) | (local.tm_min << 5) | (local.tm_sec / 2));
  dos_date_ = static_cast<std::uint16_t>(((year - 1980) << 9) | ((local.tm_mon + 1) << 5) | local.tm_mday);
}

core::Result<ZipWriter> ZipWriter::create(const std::filesystem::path& path) {
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "wb"));
  if (!file) return io_error("cannot create the zip archive");
  return ZipWriter(std::move(file), path);
}

core::Status ZipWriter::write(std::span<const std::uint8_t> bytes) {
  if (bytes.empty()) return {};
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_.get()) != bytes.size()) return io_error("writing the zip archive failed");
  offset_ += bytes.size();
  return {};
}

core::Status ZipWriter::add(std::string_view name, std::span<const std::uint8_t> data, ZipMethod method) {
  if (!file_ || finished_) return core::make_error(core::ErrorCode::kInvalidArgument, "the zip archive is finished");
  if (!valid_name(name)) return core::make_error(core::ErrorCode::kInvalidArgument, "invalid zip entry name");
  if (entries_.size() >= 0xFFFF) return core::make_error(core::ErrorCode::kResourceExhausted, "too many zip entries");
  if (data.size() > kMaxOffset) return core::make_error(core::ErrorCode::kResourceExhausted, "zip entry over 4 GiB");
  std::vector<std::uint8_t> deflated;
  std::span<const std::uint8_t> payload = data;
  if (method == ZipMethod::kDeflate) {
    auto d = deflate_raw(data);
    if (!d) return d.error();
    deflated = std::move(*d);
    payload = deflated;
  }
  Entry e;
  e.name = std::string(name);
  e.crc = static_cast<std::uint32_t>(crc32_z(crc32_z(0L, Z_NULL, 0), data.data(), data.size()));
  e.compressed = static_cast<std::uint32_t>(payload.size());
  e.size = static_cast<std::uint32_t>(data.size());
  e.method = method == ZipMethod::kDeflate ? 8 : 0;
  std::vector<std::uint8_t> header;
  header.reserve(30 + name.size());
  put32(header, kLocalHeader);
  put16(header, kVersion);
  put16(header, kUtf8Names);
  put16(header, e.method);
  put16(header, dos_time_);
  put16(header, dos_date_);
  put32(header, e.crc);
  put32(header, e.compressed);
  put32(header, e.size);
  put16(header, static_cast<std::uint16_t>(name.size()));
  put16(header, 0);
  put_name(header, name);
  // Room for this entry and the central directory (46 + name per entry + 22) under 4 GiB.
  const std::uint64_t directory = (entries_.size() + 1) * 46u + 22u;
  std::uint64_t names = name.size();
  for (const auto& x : entries_) names += x.name.size();
  if (offset_ + header.size() + payload.size() + directory + names > kMaxOffset) {
    return core::make_error(core::ErrorCode::kResourceExhausted, "zip archive over 4 GiB");
  }
  e.offset = static_cast<std::uint32_t>(offset_);
  if (auto s = write(header); !s) return s;
  if (auto s = write(payload); !s) return s;
  entries_.push_back(std::move(e));
  return {};
}

core::Status ZipWriter::finish() {
  if (!file_ || finished_) return core::make_error(core::ErrorCode::kInvalidArgument, "the zip archive is finished");
  const std::uint64_t start = offset_;
  std::vector<std::uint8_t> directory;
  for (const Entry& e : entries_) {
    put32(directory, kCentralHeader);
    put16(directory, kVersion);  // made by: MS-DOS/FAT attributes, version 2.0
    put16(directory, kVersion);
    put16(directory, kUtf8Names);
    put16(directory, e.method);
    put16(directory, dos_time_);
    put16(directory, dos_date_);
    put32(directory, e.crc);
    put32(directory, e.compressed);
    put32(directory, e.size);
    put16(directory, static_cast<std::uint16_t>(e.name.size()));
    put16(directory, 0);  // extra
    put16(directory, 0);  // comment
    put16(directory, 0);  // disk
    put16(directory, 0);  // internal attributes
    put32(directory, 0);  // external attributes
    put32(directory, e.offset);
    put_name(directory, e.name);
  }
  const auto headers = static_cast<std::uint32_t>(directory.size());
  put32(directory, kEndOfCentral);
  put16(directory, 0);  // this disk
  put16(directory, 0);  // disk of the central directory
  put16(directory, static_cast<std::uint16_t>(entries_.size()));
  put16(directory, static_cast<std::uint16_t>(entries_.size()));
  put32(directory, headers);
  put32(directory, static_cast<std::uint32_t>(start));
  put16(directory, 0);  // comment
  if (auto s = write(directory); !s) return s;
  finished_ = true;
  std::FILE* f = file_.release();
  if (std::fclose(f) != 0) return io_error("closing the zip archive failed");
  return {};
}

}  // namespace fluocast::io
