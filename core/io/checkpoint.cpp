// Writing and checking checkpoint files (see checkpoint.hpp for the layout).
#include "core/io/checkpoint.hpp"

#include "base/errors.hpp"
#include "core/system/build_info.hpp"

#include <fmt/format.h>

#include <fstream>

namespace barchan {

namespace {

constexpr char header_magic[8] = {'B', 'A', 'R', 'C', 'H', 'K', 'P', 'T'};
constexpr char trailer_magic[8] = {'B', 'A', 'R', 'C', 'H', 'E', 'N', 'D'};
constexpr std::size_t trailer_size = 8 + 2 * sizeof(std::uint64_t);
constexpr std::size_t buffer_limit = std::size_t(1) << 22;

// FNV-1a, 64 bit (Fowler, Noll, Vo; the offset basis and prime of the published 64-bit variant).
constexpr std::uint64_t fnv_offset_basis = 14695981039346656037ull;
constexpr std::uint64_t fnv_prime = 1099511628211ull;
std::uint64_t fnv1a(std::uint64_t hash, const char* data, std::size_t bytes) {
  for (std::size_t i = 0; i < bytes; ++i) {
    hash ^= static_cast<unsigned char>(data[i]);
    hash *= fnv_prime;
  }
  return hash;
}

template <class T>
void append(std::vector<char>& out, const T& v) {
  const char* p = reinterpret_cast<const char*>(&v);
  out.insert(out.end(), p, p + sizeof(T));
}

std::string describe(const std::vector<std::uint64_t>& extents) {
  if (extents.empty()) return "a scalar";
  std::string s;
  for (const auto e : extents) s += (s.empty() ? "" : " x ") + std::to_string(e);
  return s;
}

}  // namespace

CheckpointWriter::CheckpointWriter(const std::string& path)
    : file_(path), checksum_(fnv_offset_basis) {
  std::vector<char> header(header_magic, header_magic + 8);
  append(header, checkpoint_format_version);
  const std::string identity = checkpoint_build_identity();
  append(header, static_cast<std::uint32_t>(identity.size()));
  header.insert(header.end(), identity.begin(), identity.end());
  file_.write(header.data(), header.size());
  buffer_.reserve(buffer_limit);
}

void CheckpointWriter::put(const void* data, std::size_t bytes) {
  const char* p = static_cast<const char*>(data);
  checksum_ = fnv1a(checksum_, p, bytes);
  payload_bytes_ += bytes;
  if (buffer_.size() + bytes > buffer_limit) drain();
  if (bytes >= buffer_limit)
    file_.write(p, bytes);
  else
    buffer_.insert(buffer_.end(), p, p + bytes);
}

void CheckpointWriter::drain() {
  file_.write(buffer_.data(), buffer_.size());
  buffer_.clear();
}

void CheckpointWriter::record(const std::string& name, std::uint32_t element_size,
                              const std::vector<std::uint64_t>& extents, const void* data,
                              std::uint64_t bytes) {
  std::vector<char> head;
  append(head, static_cast<std::uint32_t>(name.size()));
  head.insert(head.end(), name.begin(), name.end());
  append(head, element_size);
  append(head, static_cast<std::uint32_t>(extents.size()));
  for (const auto e : extents) append(head, e);
  append(head, bytes);
  put(head.data(), head.size());
  put(data, bytes);
}

void CheckpointWriter::text(const std::string& name, const std::string& s) {
  record(name, 1, {s.size()}, s.data(), s.size());
}

void CheckpointWriter::commit(const std::string& previous) {
  drain();
  std::vector<char> trailer(trailer_magic, trailer_magic + 8);
  append(trailer, payload_bytes_);
  append(trailer, checksum_);
  file_.write(trailer.data(), trailer.size());
  file_.commit(previous);
}

CheckpointReader::CheckpointReader(const std::string& path) : path_(path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) fail("cannot be opened");
  const std::streamoff size = in.tellg();
  file_.resize(static_cast<std::size_t>(size));
  in.seekg(0);
  in.read(file_.data(), size);
  if (!in) fail("cannot be read");

  auto read_u32 = [&](std::size_t at) {
    std::uint32_t v;
    std::memcpy(&v, file_.data() + at, sizeof v);
    return v;
  };
  if (file_.size() < 16 || std::memcmp(file_.data(), header_magic, 8) != 0)
    fail("is not a barchan checkpoint (wrong magic)");
  const std::uint32_t version = read_u32(8);
  if (version != checkpoint_format_version)
    fail(fmt::format("has format version {}, this build reads version {}", version,
                     checkpoint_format_version));
  const std::uint32_t identity_size = read_u32(12);
  if (16 + std::size_t(identity_size) + trailer_size > file_.size())
    fail("is truncated (shorter than its header)");
  const std::string identity(file_.data() + 16, identity_size);
  if (identity != checkpoint_build_identity())
    fail(
        fmt::format("was written by another build ({}); this is {}: a checkpoint resumes bit "
                    "for bit only on the build that wrote it",
                    identity, checkpoint_build_identity()));
  position_ = 16 + identity_size;
  payload_end_ = file_.size() - trailer_size;
  std::uint64_t payload_bytes, checksum;
  std::memcpy(&payload_bytes, file_.data() + payload_end_ + 8, 8);
  std::memcpy(&checksum, file_.data() + payload_end_ + 16, 8);
  if (std::memcmp(file_.data() + payload_end_, trailer_magic, 8) != 0 ||
      payload_bytes != payload_end_ - position_)
    fail("is truncated or torn (no complete trailer)");
  if (fnv1a(fnv_offset_basis, file_.data() + position_, payload_bytes) != checksum)
    fail("is corrupt (its payload checksum does not match)");
}

void CheckpointReader::fail(const std::string& what) const {
  throw InputError(fmt::format("checkpoint '{}' {}", path_, what));
}

CheckpointReader::Record CheckpointReader::peek(std::size_t& at) const {
  auto take = [&](void* out, std::size_t bytes) {
    if (at + bytes > payload_end_) fail("ends inside a record");
    std::memcpy(out, file_.data() + at, bytes);
    at += bytes;
  };
  Record r;
  std::uint32_t name_size = 0, rank = 0;
  take(&name_size, sizeof name_size);
  if (at + name_size > payload_end_) fail("ends inside a record");
  r.name.assign(file_.data() + at, name_size);
  at += name_size;
  take(&r.element_size, sizeof r.element_size);
  take(&rank, sizeof rank);
  if (rank > 8) fail(fmt::format("has a record '{}' of rank {}", r.name, rank));
  r.extents.resize(rank);
  for (auto& e : r.extents) take(&e, sizeof e);
  take(&r.bytes, sizeof r.bytes);
  if (r.bytes > payload_end_ - at) fail(fmt::format("ends inside record '{}'", r.name));
  r.data = file_.data() + at;
  at += r.bytes;
  return r;
}

CheckpointReader::Record CheckpointReader::next(const std::string& name, std::uint32_t element_size,
                                                unsigned rank) {
  if (position_ >= payload_end_)
    fail(fmt::format("ends before '{}': it was written by a run without that state", name));
  const Record r = peek(position_);
  if (r.name != name)
    fail(fmt::format("holds '{}' where this scene expects '{}': it does not belong to this scene",
                     r.name, name));
  if (r.element_size != element_size || r.extents.size() != rank)
    fail(fmt::format("holds '{}' as {} of {}-byte values, expected rank {} of {}-byte values", name,
                     describe(r.extents), r.element_size, rank, element_size));
  return r;
}

void CheckpointReader::refuse_shape(const Record& r,
                                    const std::vector<std::uint64_t>& expected) const {
  fail(fmt::format("holds '{}' of {}, this scene has {} (a different grid or scene)", r.name,
                   describe(r.extents), describe(expected)));
}

void CheckpointReader::refuse_non_finite(const Record& r, double value, std::size_t index) const {
  fail(fmt::format("holds a non-finite value {} in '{}' at element {}", value, r.name, index));
}

std::string CheckpointReader::text(const std::string& name) {
  const Record r = next(name, 1, 1);
  return std::string(r.data, r.bytes);
}

void CheckpointReader::finish() const {
  if (position_ != payload_end_) {
    std::size_t at = position_;
    fail(fmt::format("holds '{}' and more that this scene does not read", peek(at).name));
  }
}

}  // namespace barchan
