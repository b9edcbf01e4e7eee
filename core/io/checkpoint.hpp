// The checkpoint file format (DIR/checkpoint.bin): what `barchan resume` continues a run from.
//
//   header   "BARCHKPT", u32 format version, u32 length + the build identity text
//   payload  named records, in the order the modules save them: u32 length + name, u32 element
//            size, u32 rank, u64 extents[rank], u64 byte count, the bytes (host byte order)
//   trailer  "BARCHEND", u64 payload bytes, u64 FNV-1a 64 checksum of the payload
//
// A Kokkos View is saved whole (ghosts, unused slots) from a host copy, and restored to the same
// extents, so that the resumed run reads exactly the bits the uninterrupted one would. The reader
// refuses, with one line naming the file, a wrong magic, another format version, another build
// (build_info.hpp's checkpoint_build_identity), a torn or corrupt payload, and a record it did not
// expect.
#pragma once

#include "core/io/output_files.hpp"

#include <Kokkos_Core.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

namespace barchan {

// 2: outputs serialize themselves; 3: the DEM batch state (status-read results, pending rebuild);
// 4: the contact history's precision (dem.float_history), the walls near each grain
// 5: the coupling's per-grain state by grain id (coupling.grain_ids, .grain_state)
inline constexpr std::uint32_t checkpoint_format_version = 5;

// Writes a checkpoint through an AtomicFile: `path` holds the previous file until commit().
class CheckpointWriter {
 public:
  explicit CheckpointWriter(const std::string& path);  // throws RunError

  template <class T>
  void value(const std::string& name, const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    record(name, sizeof(T), {}, &v, sizeof(T));
  }
  void text(const std::string& name, const std::string& s);
  template <class T>
  void values(const std::string& name, const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    record(name, sizeof(T), std::vector<std::uint64_t>(1, v.size()), v.data(),
           v.size() * sizeof(T));
  }
  template <class View>
  void view(const std::string& name, const View& v) {
    const auto host = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), v);
    std::vector<std::uint64_t> extents(View::rank);
    for (unsigned r = 0; r < View::rank; ++r) extents[r] = v.extent(r);
    record(name, sizeof(typename View::value_type), extents, host.data(),
           host.span() * sizeof(typename View::value_type));
  }
  // Trailer, fsync, rename (the file `path` held moves to `previous`, when given). Throws RunError.
  void commit(const std::string& previous = "");

 private:
  void record(const std::string& name, std::uint32_t element_size,
              const std::vector<std::uint64_t>& extents, const void* data, std::uint64_t bytes);
  void put(const void* data, std::size_t bytes);  // payload bytes: buffered and summed
  void drain();

  AtomicFile file_;
  std::vector<char> buffer_;
  std::uint64_t payload_bytes_ = 0, checksum_;
};

// Reads and checks a whole checkpoint at construction (throws InputError naming the file); then
// hands out its records in the order they were written.
class CheckpointReader {
 public:
  explicit CheckpointReader(const std::string& path);

  const std::string& path() const { return path_; }
  template <class T>
  T value(const std::string& name) {
    static_assert(std::is_trivially_copyable_v<T>);
    const Record r = next(name, sizeof(T), 0);
    T v;
    std::memcpy(&v, r.data, sizeof(T));
    check_finite(r, &v, 1);
    return v;
  }
  std::string text(const std::string& name);
  template <class T>
  std::vector<T> values(const std::string& name) {
    static_assert(std::is_trivially_copyable_v<T>);
    const Record r = next(name, sizeof(T), 1);
    std::vector<T> v(r.extents[0]);
    if (!v.empty()) std::memcpy(v.data(), r.data, v.size() * sizeof(T));
    check_finite(r, v.data(), v.size());
    return v;
  }
  // Restores `v` to the saved extents and contents; reallocates it (keeping its label) when the
  // extents differ, unless `same_shape`, which refuses a different shape (a field on the grid).
  template <class View>
  void view(const std::string& name, View& v, bool same_shape = false) {
    using Value = typename View::value_type;
    const Record r = next(name, sizeof(Value), View::rank);
    std::vector<std::uint64_t> now(View::rank);
    bool differs = false, static_differs = false;
    for (unsigned k = 0; k < View::rank; ++k) {
      now[k] = v.extent(k);
      differs = differs || r.extents[k] != v.extent(k);
      static_differs = static_differs || (k >= View::rank_dynamic && r.extents[k] != v.extent(k));
    }
    if (differs && (same_shape || static_differs)) refuse_shape(r, now);
    if (differs) {  // the dynamic extents come first in a Kokkos View
      std::array<std::size_t, 8> e;
      e.fill(KOKKOS_IMPL_CTOR_DEFAULT_ARG);
      for (unsigned k = 0; k < View::rank_dynamic; ++k) e[k] = r.extents[k];
      const std::string label = v.label().empty() ? name : v.label();
      v = View(Kokkos::view_alloc(Kokkos::WithoutInitializing, label), e[0], e[1], e[2], e[3], e[4],
               e[5], e[6], e[7]);
    }
    const auto host = Kokkos::create_mirror_view(v);
    if (host.span() * sizeof(Value) != r.bytes) refuse_shape(r, now);
    std::memcpy(host.data(), r.data, r.bytes);
    check_finite(r, host.data(), host.span());
    Kokkos::deep_copy(v, host);
  }
  void finish() const;  // every record was read

 private:
  struct Record {
    std::string name;
    std::uint32_t element_size = 0;
    std::vector<std::uint64_t> extents;
    const char* data = nullptr;
    std::uint64_t bytes = 0;
  };
  Record peek(std::size_t& position) const;
  // A floating-point record holds finite numbers only: the run stops at a non-finite state before
  // it checkpoints, so one here is damage that the checksum did not catch, or a foreign writer.
  template <class T>
  void check_finite(const Record& r, const T* data, std::size_t n) const {
    if constexpr (std::is_floating_point_v<T>) {
      for (std::size_t i = 0; i < n; ++i)
        if (!std::isfinite(data[i])) refuse_non_finite(r, static_cast<double>(data[i]), i);
    }
  }
  [[noreturn]] void refuse_non_finite(const Record& r, double value, std::size_t index) const;
  Record next(const std::string& name, std::uint32_t element_size, unsigned rank);
  [[noreturn]] void refuse_shape(const Record& r, const std::vector<std::uint64_t>& expected) const;
  [[noreturn]] void fail(const std::string& what) const;

  std::string path_;
  std::vector<char> file_;
  std::size_t position_ = 0, payload_end_ = 0;
};

}  // namespace barchan
