// HDF5 files built in memory and written atomically, for snapshots (see hdf5_file.hpp).
#include "core/io/hdf5_file.hpp"

#include "base/errors.hpp"
#include "core/io/output_files.hpp"

#include <fmt/format.h>

#if defined(BARCHAN_HAVE_HDF5)
#include <hdf5.h>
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

}  // namespace

bool hdf5_available() {
  return true;
}

Hdf5File::Hdf5File(std::string path) : path_(std::move(path)) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // failures are reported as RunError, not printed
  // The core driver keeps the whole file in memory (grown 1 MiB at a time, no backing store).
  const Handle access{H5Pcreate(H5P_FILE_ACCESS), H5Pclose};
  if (access.id >= 0 && H5Pset_fapl_core(access.id, std::size_t(1) << 20, 0) >= 0)
    file_ = H5Fcreate(path_.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access.id);
  if (file_ < 0)
    throw RunError(fmt::format("cannot create '{}' in memory (HDF5: {})", path_, hdf5_reason()));
}

Hdf5File::~Hdf5File() {
  if (file_ >= 0) H5Fclose(file_);
  H5Eclear2(H5E_DEFAULT);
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

RunError attribute_error(const std::string& name, const std::string& file) {
  return RunError(
      fmt::format("cannot write attribute '{}' of '{}' (HDF5: {})", name, file, hdf5_reason()));
}

}  // namespace

template <class T>
void Hdf5File::write(const std::string& name, const std::vector<T>& data,
                     const std::vector<std::size_t>& shape, const std::string& unit,
                     const std::string& description) {
  std::vector<hsize_t> dims(shape.begin(), shape.end());
  std::size_t size = 1;
  for (const std::size_t n : shape) size *= n;
  if (size != data.size())
    throw std::logic_error(
        fmt::format("HDF5 dataset '{}': {} values for a shape of {}", name, data.size(), size));
  const Handle space{H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr),
                     H5Sclose};
  const Handle dataset{H5Dcreate2(file_, name.c_str(), Types<T>::file(), space.id, H5P_DEFAULT,
                                  H5P_DEFAULT, H5P_DEFAULT),
                       H5Dclose};
  const bool ok =
      dataset.id >= 0 &&
      H5Dwrite(dataset.id, Types<T>::memory(), H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()) >= 0 &&
      string_attribute(dataset.id, "unit", unit) &&
      string_attribute(dataset.id, "description", description);
  if (!ok)
    throw RunError(
        fmt::format("cannot write dataset '{}' of '{}' (HDF5: {})", name, path_, hdf5_reason()));
}

void Hdf5File::attribute(const std::string& name, double value) {
  if (!numeric_attribute(file_, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value, 0))
    throw attribute_error(name, path_);
}

void Hdf5File::attribute(const std::string& name, std::int64_t value) {
  if (!numeric_attribute(file_, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value, 0))
    throw attribute_error(name, path_);
}

void Hdf5File::attribute(const std::string& name, const std::vector<double>& values) {
  if (values.empty() || !numeric_attribute(file_, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                                           values.data(), values.size()))
    throw attribute_error(name, path_);
}

void Hdf5File::attribute(const std::string& name, const std::string& value) {
  if (!string_attribute(file_, name, value)) throw attribute_error(name, path_);
}

void Hdf5File::commit() {
  std::string image;
  bool ok = H5Fflush(file_, H5F_SCOPE_GLOBAL) >= 0;
  const ssize_t size = ok ? H5Fget_file_image(file_, nullptr, 0) : -1;
  if (size > 0) {
    image.resize(static_cast<std::size_t>(size));
    ok = H5Fget_file_image(file_, image.data(), image.size()) == size;
  }
  ok = H5Fclose(file_) >= 0 && ok && size > 0;
  file_ = -1;
  if (!ok) throw RunError(fmt::format("cannot assemble '{}' (HDF5: {})", path_, hdf5_reason()));
  write_file_atomically(path_, image);
}

#else  // no HDF5 in this build

bool hdf5_available() {
  return false;
}

Hdf5File::Hdf5File(std::string path) : path_(std::move(path)) {
  throw RunError(
      fmt::format("cannot write '{}': this build has no HDF5 (BARCHAN_ENABLE_HDF5=OFF)", path_));
}
Hdf5File::~Hdf5File() = default;
template <class T>
void Hdf5File::write(const std::string&, const std::vector<T>&, const std::vector<std::size_t>&,
                     const std::string&, const std::string&) {}
void Hdf5File::attribute(const std::string&, double) {}
void Hdf5File::attribute(const std::string&, std::int64_t) {}
void Hdf5File::attribute(const std::string&, const std::vector<double>&) {}
void Hdf5File::attribute(const std::string&, const std::string&) {}
void Hdf5File::commit() {}

#endif

template void Hdf5File::write(const std::string&, const std::vector<double>&,
                              const std::vector<std::size_t>&, const std::string&,
                              const std::string&);
template void Hdf5File::write(const std::string&, const std::vector<std::int64_t>&,
                              const std::vector<std::size_t>&, const std::string&,
                              const std::string&);
template void Hdf5File::write(const std::string&, const std::vector<std::int32_t>&,
                              const std::vector<std::size_t>&, const std::string&,
                              const std::string&);
template void Hdf5File::write(const std::string&, const std::vector<std::uint8_t>&,
                              const std::vector<std::size_t>&, const std::string&,
                              const std::string&);

}  // namespace barchan
