// Hdf5File: one HDF5 file written in one piece under its final name, so that a full disk or an
// unwritable directory is one RunError and never a torn or half-written .h5 there. It holds what
// snapshots need: contiguous datasets of doubles and integers in row-major order, each with
// "unit" and "description" string attributes, and numeric or string attributes on the root
// group. HDF5's own error printing is silenced: a failure is a RunError naming the file and HDF5's
// innermost reason. Plain host code (no Kokkos), so that hdf5.h never meets nvcc. In a build
// without HDF5 (BARCHAN_ENABLE_HDF5=OFF) the constructor throws; callers refuse snapshot scenes
// up front with hdf5_available().
//
// Two kinds. A file of one rank is built in memory (HDF5's core driver) and written by commit()
// through write_file_atomically. A file of every rank (every_rank()) is written by all the MPI
// ranks together, each its own part of each dataset (write_part): through parallel HDF5 (the
// MPI-IO driver, every rank writing its hyperslabs collectively into a temporary file that rank
// 0 renames once all is written) where the build's HDF5 has it; otherwise each rank's parts go to
// rank 0, which assembles and writes the file in memory. Either way a failure on any rank is a
// RunError on every rank at commit().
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
  // A file every rank writes (collective: every rank makes every call, in the same order, with
  // the same names, shapes and attributes). Whole datasets (write) and attributes take rank 0's
  // values; write_part takes each rank's own part. `through_rank_0`: gathered on rank 0 even
  // where the build's HDF5 is parallel (for file systems whose MPI-IO is unreliable, and to test
  // that path).
  static Hdf5File every_rank(std::string path, bool through_rank_0 = false);
  ~Hdf5File();
  Hdf5File(Hdf5File&& other) noexcept;
  Hdf5File(const Hdf5File&) = delete;
  Hdf5File& operator=(const Hdf5File&) = delete;
  Hdf5File& operator=(Hdf5File&&) = delete;

  // A dataset of the given shape (row-major, the last index fastest); data.size() must be the
  // product of the shape. T is double (stored as IEEE float64), std::int64_t, std::int32_t or
  // std::uint8_t (stored little-endian).
  template <class T>
  void write(const std::string& name, const std::vector<T>& data,
             const std::vector<std::size_t>& shape, const std::string& unit,
             const std::string& description);
  // A dataset of `shape` of which this rank holds the box `offset` .. offset + count (each
  // rank's own, row-major in `mine`; no two ranks' boxes overlap and together they cover the
  // dataset). On a file of one rank the box is the whole dataset.
  template <class T>
  void write_part(const std::string& name, const std::vector<T>& mine,
                  const std::vector<std::size_t>& shape, const std::vector<std::size_t>& offset,
                  const std::vector<std::size_t>& count, const std::string& unit,
                  const std::string& description);

  // Attributes of the root group: a float64, an int64, a float64 vector, a fixed-length string.
  void attribute(const std::string& name, double value);
  void attribute(const std::string& name, std::int64_t value);
  void attribute(const std::string& name, const std::vector<double>& values);
  void attribute(const std::string& name, const std::string& value);

  // Writes the file to its path atomically (collective for every_rank()). Throws RunError.
  void commit();

 private:
  enum class Kind { one_rank, gathered, mpi_io };
  Hdf5File(std::string path, Kind kind);
  // Whether this rank makes the HDF5 calls (on a gathered file only rank 0 does).
  bool writes() const;
  // A failure: thrown at once on a file of one rank, kept for commit() on a file of every rank
  // (its ranks must go on making the same collective calls).
  void fail(const std::string& message);

  std::string path_;
  Kind kind_ = Kind::one_rank;
  std::int64_t file_ = -1;  // the hid_t of the open file (-1: none)
  std::string failure_;     // the first failure on this rank (every_rank files)
};

}  // namespace barchan
