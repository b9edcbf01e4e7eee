// Hdf5File: one HDF5 file built in memory (HDF5's core driver) and written by commit() in one
// piece through write_file_atomically (a temporary name, then a rename), so that a full disk or an
// unwritable directory is one RunError and never a torn or half-written .h5 under its final name.
// It holds what snapshots need: contiguous datasets of doubles and integers in row-major order,
// each with "unit" and "description" string attributes, and numeric or string attributes on the
// root group. HDF5's own error printing is silenced: a failure is a RunError naming the file and
// HDF5's innermost reason. Plain host code (no Kokkos), so that hdf5.h never meets nvcc. In a
// build without HDF5 (BARCHAN_ENABLE_HDF5=OFF) the constructor throws; callers refuse snapshot
// scenes up front with hdf5_available().
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace barchan {

// True when this build can write HDF5 files.
bool hdf5_available();

class Hdf5File {
 public:
  explicit Hdf5File(std::string path);  // nothing is written before commit(); throws RunError
  ~Hdf5File();
  Hdf5File(const Hdf5File&) = delete;
  Hdf5File& operator=(const Hdf5File&) = delete;

  // A dataset of the given shape (row-major, the last index fastest); data.size() must be the
  // product of the shape. T is double (stored as IEEE float64), std::int64_t, std::int32_t or
  // std::uint8_t (stored little-endian).
  template <class T>
  void write(const std::string& name, const std::vector<T>& data,
             const std::vector<std::size_t>& shape, const std::string& unit,
             const std::string& description);

  // Attributes of the root group: a float64, an int64, a float64 vector, a fixed-length string.
  void attribute(const std::string& name, double value);
  void attribute(const std::string& name, std::int64_t value);
  void attribute(const std::string& name, const std::vector<double>& values);
  void attribute(const std::string& name, const std::string& value);

  // Writes the file to its path atomically. Throws RunError.
  void commit();

 private:
  std::string path_;
  std::int64_t file_ = -1;  // the hid_t of the file in memory (-1: none)
};

}  // namespace barchan
