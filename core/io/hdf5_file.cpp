// HDF5 files written atomically, in memory or by every rank through MPI-IO, for snapshots (see
// hdf5_file.hpp).
#include "core/io/hdf5_file.hpp"

#include "base/errors.hpp"
#include "core/io/output_files.hpp"
#include "core/system/parallel.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <cstring>
#include <stdexcept>

#if defined(BARCHAN_HAVE_HDF5)
#include <hdf5.h>  // with a parallel HDF5 (H5_HAVE_PARALLEL) it includes mpi.h
#if defined(BARCHAN_HAVE_MPI) && defined(H5_HAVE_PARALLEL)
#define BARCHAN_HDF5_MPI_IO 1
#endif
#endif

namespace barchan {

#if defined(BARCHAN_HAVE_HDF5)

namespace {

// HDF5's innermost (most specific) reason for the last failure, on one line; clears the stack.
std::string hdf5_reason() {
  std::string reason;
  auto innermost = [](unsigned n, const H5E_error2_t* error, void* out) -> herr_t {
    if (n == 0 && error->desc) *static_cast<std::string*>(out) = error->desc;
    return 0;
  };
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, innermost, &reason);
  H5Eclear2(H5E_DEFAULT);
  for (char& c : reason)
    if (c == '\n') c = ' ';
  return reason.empty() ? "unknown HDF5 error" : reason;
}

// An HDF5 identifier closed by `close` when it goes out of scope.
struct Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  ~Handle() {
    if (id >= 0) close(id);
  }
};

template <class T>
struct Types;
template <>
struct Types<double> {
  static hid_t file() { return H5T_IEEE_F64LE; }
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
};
template <>
struct Types<std::int64_t> {
  static hid_t file() { return H5T_STD_I64LE; }
  static hid_t memory() { return H5T_NATIVE_INT64; }
};
template <>
struct Types<std::int32_t> {
  static hid_t file() { return H5T_STD_I32LE; }
  static hid_t memory() { return H5T_NATIVE_INT32; }
};
template <>
struct Types<std::uint8_t> {
  static hid_t file() { return H5T_STD_U8LE; }
  static hid_t memory() { return H5T_NATIVE_UINT8; }
};

// A file image in memory (the core driver: grown 1 MiB at a time, no backing store); -1 on failure.
hid_t create_in_memory(const std::string& path) {
  const Handle access{H5Pcreate(H5P_FILE_ACCESS), H5Pclose};
  if (access.id < 0 || H5Pset_fapl_core(access.id, std::size_t(1) << 20, 0) < 0) return -1;
  return H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.id);
}

std::string temporary_of(const std::string& path) {
  return path + ".tmp";
}

}  // namespace

bool hdf5_available() {
  return true;
}

Hdf5File::Hdf5File(std::string path) : Hdf5File(std::move(path), Kind::one_rank) {}

Hdf5File Hdf5File::every_rank(std::string path, bool through_rank_0) {
  if (parallel::size() == 1) return Hdf5File(std::move(path), Kind::one_rank);
#if defined(BARCHAN_HDF5_MPI_IO)
  if (!through_rank_0) return Hdf5File(std::move(path), Kind::mpi_io);
#endif
  (void)through_rank_0;
  return Hdf5File(std::move(path), Kind::gathered);
}

Hdf5File::Hdf5File(std::string path, Kind kind) : path_(std::move(path)), kind_(kind) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // failures are reported as RunError, not printed
  if (kind_ == Kind::mpi_io) {
#if defined(BARCHAN_HDF5_MPI_IO)
    const Handle access{H5Pcreate(H5P_FILE_ACCESS), H5Pclose};
    if (access.id >= 0 && H5Pset_fapl_mpio(access.id, MPI_COMM_WORLD, MPI_INFO_NULL) >= 0)
      file_ = H5Fcreate(temporary_of(path_).c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.id);
    if (file_ < 0)
      fail(fmt::format("cannot create '{}' (HDF5 through MPI-IO: {})", temporary_of(path_),
                       hdf5_reason()));
#endif
    return;
  }
  if (!writes()) return;
  file_ = create_in_memory(path_);
  if (file_ < 0) fail(fmt::format("cannot create '{}' in memory (HDF5: {})", path_, hdf5_reason()));
}

Hdf5File::Hdf5File(Hdf5File&& other) noexcept
    : path_(std::move(other.path_)),
      kind_(other.kind_),
      file_(other.file_),
      failure_(std::move(other.failure_)) {
  other.file_ = -1;
  other.path_.clear();
}

Hdf5File::~Hdf5File() {
  if (file_ >= 0) H5Fclose(file_);  // (collective for MPI-IO: every rank unwinds alike)
  H5Eclear2(H5E_DEFAULT);
  if (kind_ == Kind::mpi_io && !path_.empty() && parallel::is_root())
    std::remove(temporary_of(path_).c_str());  // not committed: no temporary left behind
}

bool Hdf5File::writes() const {
  return failure_.empty() && (kind_ != Kind::gathered || parallel::is_root());
}

void Hdf5File::fail(const std::string& message) {
  if (kind_ == Kind::one_rank) throw RunError(message);
  if (failure_.empty()) failure_ = message;
}

namespace {

// Attaches a fixed-length string attribute to `object`; false on failure.
bool string_attribute(hid_t object, const std::string& name, const std::string& value) {
  const Handle type{H5Tcopy(H5T_C_S1), H5Tclose};
  if (type.id < 0 || H5Tset_size(type.id, value.empty() ? 1 : value.size()) < 0 ||
      H5Tset_strpad(type.id, H5T_STR_NULLPAD) < 0)
    return false;
  const Handle space{H5Screate(H5S_SCALAR), H5Sclose};
  const Handle attribute{
      H5Acreate2(object, name.c_str(), type.id, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  return attribute.id >= 0 && H5Awrite(attribute.id, type.id, value.c_str()) >= 0;
}

// Attaches a numeric attribute of `count` values (a scalar when count is 0) to `object`.
bool numeric_attribute(hid_t object, const std::string& name, hid_t file_type, hid_t memory_type,
                       const void* values, std::size_t count) {
  const hsize_t dims[1] = {count};
  const Handle space{count == 0 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, dims, nullptr),
                     H5Sclose};
  const Handle attribute{
      H5Acreate2(object, name.c_str(), file_type, space.id, H5P_DEFAULT, H5P_DEFAULT), H5Aclose};
  return attribute.id >= 0 && H5Awrite(attribute.id, memory_type, values) >= 0;
}

std::string attribute_error(const std::string& name, const std::string& file) {
  return fmt::format("cannot write attribute '{}' of '{}' (HDF5: {})", name, file, hdf5_reason());
}

}  // namespace

namespace {

// Creates dataset `name` of `shape` in `file` and writes into it what `write(dataset, space)`
// writes, then its attributes; false on failure.
template <class T, class Write>
bool create_dataset(hid_t file, const std::string& name, const std::vector<std::size_t>& shape,
                    const std::string& unit, const std::string& description, Write&& write) {
  std::vector<hsize_t> dims(shape.begin(), shape.end());
  const Handle space{H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                     H5Sclose};
  const Handle dataset{H5Dcreate2(file, name.c_str(), Types<T>::file(), space.id, H5P_DEFAULT,
                                  H5P_DEFAULT, H5P_DEFAULT),
                       H5Dclose};
  return dataset.id >= 0 && write(dataset.id, space.id) &&
         string_attribute(dataset.id, "unit", unit) &&
         string_attribute(dataset.id, "description", description);
}

std::size_t product(const std::vector<std::size_t>& n) {
  std::size_t p = 1;
  for (const std::size_t k : n) p *= k;
  return p;
}

// Copies a box of `count` at `offset` (row-major in `box`) into `whole` of `shape`: one run of
// its last axis at a time.
template <class T>
void place_box(const std::vector<T>& box, const std::vector<std::size_t>& offset,
               const std::vector<std::size_t>& count, const std::vector<std::size_t>& shape,
               std::vector<T>& whole) {
  const std::size_t rank = shape.size(), run = count.back();
  if (product(count) == 0) return;
  std::vector<std::size_t> at(rank, 0);  // the index within the box, its last axis 0
  for (std::size_t from = 0; from < box.size(); from += run) {
    std::size_t to = 0;
    for (std::size_t d = 0; d < rank; ++d) to = to * shape[d] + offset[d] + at[d];
    std::copy(box.begin() + from, box.begin() + from + run, whole.begin() + to);
    for (std::size_t d = rank - 1; d-- > 0;) {  // the next run: odometer over the other axes
      if (++at[d] < count[d]) break;
      at[d] = 0;
    }
  }
}

// A box's offset, count and values as bytes, and back.
template <class T>
std::vector<char> box_bytes(const std::vector<std::size_t>& offset,
                            const std::vector<std::size_t>& count, const std::vector<T>& values) {
  std::vector<char> bytes(2 * offset.size() * sizeof(std::size_t) + values.size() * sizeof(T));
  char* p = bytes.data();
  for (const auto* v : {&offset, &count}) {
    std::memcpy(p, v->data(), v->size() * sizeof(std::size_t));
    p += v->size() * sizeof(std::size_t);
  }
  if (!values.empty()) std::memcpy(p, values.data(), values.size() * sizeof(T));
  return bytes;
}

}  // namespace

template <class T>
void Hdf5File::write(const std::string& name, const std::vector<T>& data,
                     const std::vector<std::size_t>& shape, const std::string& unit,
                     const std::string& description) {
  if (!writes()) return;
  if (product(shape) != data.size())
    throw std::logic_error(fmt::format("HDF5 dataset '{}': {} values for a shape of {}", name,
                                       data.size(), product(shape)));
  // Through MPI-IO every rank creates the dataset and rank 0 alone writes its values.
  const bool values = kind_ != Kind::mpi_io || parallel::is_root();
  const bool ok = create_dataset<T>(file_, name, shape, unit, description, [&](hid_t set, hid_t) {
    return !values ||
           H5Dwrite(set, Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) >= 0;
  });
  if (!ok)
    fail(fmt::format("cannot write dataset '{}' of '{}' (HDF5: {})", name, path_, hdf5_reason()));
}

template <class T>
void Hdf5File::write_part(const std::string& name, const std::vector<T>& mine,
                          const std::vector<std::size_t>& shape,
                          const std::vector<std::size_t>& offset,
                          const std::vector<std::size_t>& count, const std::string& unit,
                          const std::string& description) {
  if (offset.size() != shape.size() || count.size() != shape.size() ||
      product(count) != mine.size())
    throw std::logic_error(fmt::format("HDF5 dataset '{}': a part of {} values that is not its box",
                                       name, mine.size()));
  if (kind_ == Kind::one_rank) {
    if (product(count) != product(shape))
      throw std::logic_error("HDF5 dataset '" + name + "': one rank's part is all of it");
    write(name, mine, shape, unit, description);
    return;
  }
  if (kind_ == Kind::gathered) {  // every part to rank 0, which writes the whole
    std::vector<std::vector<char>> out(parallel::size());
    out[0] = box_bytes(offset, count, mine);
    const std::vector<std::vector<char>> in = parallel::exchange(out);
    if (!parallel::is_root()) return;
    std::vector<T> whole(product(shape));
    for (const std::vector<char>& bytes : in) {
      std::vector<std::size_t> o(shape.size()), c(shape.size());
      const char* p = bytes.data();
      for (auto* v : {&o, &c}) {
        std::memcpy(v->data(), p, v->size() * sizeof(std::size_t));
        p += v->size() * sizeof(std::size_t);
      }
      std::vector<T> values(product(c));
      if (!values.empty()) std::memcpy(values.data(), p, values.size() * sizeof(T));
      place_box(values, o, c, shape, whole);
    }
    write(name, whole, shape, unit, description);
    return;
  }
#if defined(BARCHAN_HDF5_MPI_IO)
  if (!writes()) return;
  const bool ok =
      create_dataset<T>(file_, name, shape, unit, description, [&](hid_t set, hid_t space) {
        std::vector<hsize_t> start(offset.begin(), offset.end()), size(count.begin(), count.end());
        const bool empty = mine.empty();
        const hsize_t one = 1;
        const Handle memory{
            empty ? H5Screate_simple(1, &one, nullptr)
                  : H5Screate_simple(static_cast<int>(size.size()), size.data(), nullptr),
            H5Sclose};
        const bool selected = empty ? H5Sselect_none(space) >= 0 && H5Sselect_none(memory.id) >= 0
                                    : H5Sselect_hyperslab(space, H5S_SELECT_SET, start.data(),
                                                          nullptr, size.data(), nullptr) >= 0;
        const Handle transfer{H5Pcreate(H5P_DATASET_XFER), H5Pclose};
        const T dummy{};
        return selected && transfer.id >= 0 &&
               H5Pset_dxpl_mpio(transfer.id, H5FD_MPIO_COLLECTIVE) >= 0 &&
               H5Dwrite(set, Types<T>::memory(), memory.id, space, transfer.id,
                        empty ? &dummy : mine.data()) >= 0;
      });
  if (!ok)
    fail(fmt::format("cannot write dataset '{}' of '{}' (HDF5 through MPI-IO: {})", name, path_,
                     hdf5_reason()));
#endif
}

void Hdf5File::attribute(const std::string& name, double value) {
  if (writes() && !numeric_attribute(file_, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value, 0))
    fail(attribute_error(name, path_));
}

void Hdf5File::attribute(const std::string& name, std::int64_t value) {
  if (writes() && !numeric_attribute(file_, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value, 0))
    fail(attribute_error(name, path_));
}

void Hdf5File::attribute(const std::string& name, const std::vector<double>& values) {
  if (writes() &&
      (values.empty() || !numeric_attribute(file_, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                                            values.data(), values.size())))
    fail(attribute_error(name, path_));
}

void Hdf5File::attribute(const std::string& name, const std::string& value) {
  if (writes() && !string_attribute(file_, name, value)) fail(attribute_error(name, path_));
}

void Hdf5File::commit() {
  if (kind_ == Kind::mpi_io) {
    const bool closed = file_ < 0 || H5Fclose(file_) >= 0;  // collective: every rank's parts in
    file_ = -1;
    if (!closed)
      fail(fmt::format("cannot close '{}' (HDF5 through MPI-IO: {})", temporary_of(path_),
                       hdf5_reason()));
    if (!parallel::any(!failure_.empty()) && parallel::is_root() &&
        std::rename(temporary_of(path_).c_str(), path_.c_str()) != 0)
      fail(fmt::format("cannot rename '{}' to '{}': {}", temporary_of(path_), path_,
                       std::strerror(errno)));
  } else if (writes()) {
    std::string image;
    bool ok = H5Fflush(file_, H5F_SCOPE_GLOBAL) >= 0;
    const ssize_t size = ok ? H5Fget_file_image(file_, nullptr, 0) : -1;
    if (size > 0) {
      image.resize(static_cast<std::size_t>(size));
      ok = H5Fget_file_image(file_, image.data(), image.size()) == size;
    }
    ok = H5Fclose(file_) >= 0 && ok && size > 0;
    file_ = -1;
    if (!ok) fail(fmt::format("cannot assemble '{}' (HDF5: {})", path_, hdf5_reason()));
    try {
      if (ok) write_file_atomically(path_, image);
    } catch (const RunError& e) {
      if (kind_ == Kind::one_rank) throw;
      fail(e.what());
    }
  }
  if (kind_ == Kind::one_rank) return;
  if (parallel::any(!failure_.empty()))  // every rank learns of a failure on any
    throw RunError(failure_.empty() ? fmt::format("writing '{}' failed on another rank", path_)
                                    : failure_);
  path_.clear();  // committed: nothing to remove
}

#else  // no HDF5 in this build

bool hdf5_available() {
  return false;
}

Hdf5File::Hdf5File(std::string path) : Hdf5File(std::move(path), Kind::one_rank) {}
Hdf5File Hdf5File::every_rank(std::string path, bool) {
  return Hdf5File(std::move(path), Kind::one_rank);
}
Hdf5File::Hdf5File(std::string path, Kind kind) : path_(std::move(path)), kind_(kind) {
  throw RunError(
      fmt::format("cannot write '{}': this build has no HDF5 (BARCHAN_ENABLE_HDF5=OFF)", path_));
}
Hdf5File::Hdf5File(Hdf5File&& other) noexcept : path_(std::move(other.path_)) {}
Hdf5File::~Hdf5File() = default;
template <class T>
void Hdf5File::write(const std::string&, const std::vector<T>&, const std::vector<std::size_t>&,
                     const std::string&, const std::string&) {}
template <class T>
void Hdf5File::write_part(const std::string&, const std::vector<T>&,
                          const std::vector<std::size_t>&, const std::vector<std::size_t>&,
                          const std::vector<std::size_t>&, const std::string&, const std::string&) {
}
void Hdf5File::attribute(const std::string&, double) {}
void Hdf5File::attribute(const std::string&, std::int64_t) {}
void Hdf5File::attribute(const std::string&, const std::vector<double>&) {}
void Hdf5File::attribute(const std::string&, const std::string&) {}
void Hdf5File::commit() {}

#endif

#define BARCHAN_HDF5_INSTANTIATE(T)                                                         \
  template void Hdf5File::write(const std::string&, const std::vector<T>&,                  \
                                const std::vector<std::size_t>&, const std::string&,        \
                                const std::string&);                                        \
  template void Hdf5File::write_part(                                                       \
      const std::string&, const std::vector<T>&, const std::vector<std::size_t>&,           \
      const std::vector<std::size_t>&, const std::vector<std::size_t>&, const std::string&, \
      const std::string&);
BARCHAN_HDF5_INSTANTIATE(double)
BARCHAN_HDF5_INSTANTIATE(std::int64_t)
BARCHAN_HDF5_INSTANTIATE(std::int32_t)
BARCHAN_HDF5_INSTANTIATE(std::uint8_t)
#undef BARCHAN_HDF5_INSTANTIATE

}  // namespace barchan
