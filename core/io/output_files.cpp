// Output directory handling, atomic writes and the CSV time series (see output_files.hpp).
#include "core/io/output_files.hpp"

#include "base/errors.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

namespace fs = std::filesystem;

namespace barchan {

void prepare_output_directory(const std::string& dir, bool overwrite) {
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec))
      throw InputError(fmt::format("output path '{}' exists and is not a directory", dir));
    if (!fs::is_empty(dir, ec)) {
      if (!overwrite)
        throw InputError(fmt::format(
            "output directory '{}' exists and is not empty (give --overwrite to replace it, or "
            "--out another directory)",
            dir));
      const bool earlier_run = fs::exists(fs::path(dir) / "summary.json", ec) ||
                               fs::exists(fs::path(dir) / "log.txt", ec);
      if (!earlier_run)
        throw InputError(fmt::format(
            "output directory '{}' is not empty and holds no earlier barchan run (no summary.json "
            "or log.txt): refusing to delete it even with --overwrite",
            dir));
      for (const auto& entry : fs::directory_iterator(dir)) fs::remove_all(entry.path(), ec);
      if (ec)
        throw InputError(fmt::format("cannot clear output directory '{}': {}", dir, ec.message()));
    }
  }
  fs::create_directories(dir, ec);
  if (ec)
    throw InputError(fmt::format("cannot create output directory '{}': {}", dir, ec.message()));
  check_writable(dir);
}

void check_writable(const std::string& dir) {
  // Probe writability now rather than after the first hour of a run.
  const fs::path probe = fs::path(dir) / ".barchan_write_probe";
  {
    std::ofstream out(probe);
    if (!out) throw InputError(fmt::format("output directory '{}' is not writable", dir));
  }
  std::error_code ec;
  fs::remove(probe, ec);
}

AtomicFile::AtomicFile(const std::string& path) : path_(path), temporary_(path + ".tmp") {
  fd_ = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw RunError(fmt::format("cannot create '{}': {}", temporary_, std::strerror(errno)));
}

AtomicFile::~AtomicFile() {
  if (fd_ < 0) return;
  ::close(fd_);
  ::unlink(temporary_.c_str());
}

void AtomicFile::write(const void* data, std::size_t bytes) {
  const char* p = static_cast<const char*>(data);
  while (bytes > 0) {
    const ssize_t written = ::write(fd_, p, bytes);
    if (written < 0 && errno == EINTR) continue;
    if (written <= 0)
      throw RunError(fmt::format("cannot write '{}': {}", temporary_,
                                 written < 0 ? std::strerror(errno) : "no space written"));
    p += written;
    bytes -= static_cast<std::size_t>(written);
  }
}

void AtomicFile::commit(const std::string& previous) {
  if (::fsync(fd_) != 0)
    throw RunError(
        fmt::format("cannot flush '{}' to the disk: {}", temporary_, std::strerror(errno)));
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) {
    ::unlink(temporary_.c_str());
    throw RunError(fmt::format("cannot close '{}': {}", temporary_, std::strerror(errno)));
  }
  std::error_code ec;
  if (!previous.empty() && fs::exists(path_, ec)) {
    // A second name for the current file, so that `path` exists at every moment; where the file
    // system has no hard links the file moves, and a crash before the rename below leaves it
    // under `previous` only.
    const std::string staged = previous + ".tmp";
    ::unlink(staged.c_str());
    const bool linked = ::link(path_.c_str(), staged.c_str()) == 0;
    if (std::rename(linked ? staged.c_str() : path_.c_str(), previous.c_str()) != 0) {
      const std::string reason = std::strerror(errno);
      ::unlink(temporary_.c_str());
      throw RunError(fmt::format("cannot keep '{}' as '{}': {}", path_, previous, reason));
    }
  }
  if (std::rename(temporary_.c_str(), path_.c_str()) != 0) {
    const std::string reason = std::strerror(errno);
    ::unlink(temporary_.c_str());
    throw RunError(fmt::format("cannot rename '{}' to '{}': {}", temporary_, path_, reason));
  }
  // The rename itself is durable once the directory is synced.
  const std::string dir = fs::path(path_).parent_path().string();
  const int dir_fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

void write_file_atomically(const std::string& path, const std::string& content) {
  AtomicFile file(path);
  file.write(content.data(), content.size());
  file.commit();
}

void TimeSeriesWriter::open(const std::string& path, std::vector<std::string> columns) {
  columns_ = std::move(columns);
  file_.open(path, std::ios::out | std::ios::trunc);
  if (!file_) throw RunError(fmt::format("cannot create '{}'", path));
  for (std::size_t i = 0; i < columns_.size(); ++i) file_ << (i ? "," : "") << columns_[i];
  file_ << '\n';
}

namespace {

// Cuts the CSV file `path` back to its header and the rows whose first field is at most
// `last_key` (rows are in that field's order; a torn last row, cut short without its newline,
// goes too). Returns the rows dropped, or -1 when there is no file. A header other than `header`
// throws InputError.
long long cut_rows_after(const std::string& path, const std::string& header, double last_key) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return -1;
  std::string found, line;
  std::getline(in, found);
  if (found != header)
    throw InputError(
        fmt::format("'{}' has the columns '{}', this run writes '{}'", path, found, header));
  std::uintmax_t keep = found.size() + 1;
  long long dropped = 0;
  while (std::getline(in, line)) {
    char* end = nullptr;
    const double key = std::strtod(line.c_str(), &end);
    const bool whole = !in.eof() && end != line.c_str() && *end == ',';
    if (dropped == 0 && whole && key <= last_key)
      keep += line.size() + 1;
    else
      ++dropped;
  }
  in.close();
  std::error_code ec;
  if (dropped > 0) fs::resize_file(path, keep, ec);  // one metadata update: old or new length
  if (ec) throw RunError(fmt::format("cannot shorten '{}': {}", path, ec.message()));
  return dropped;
}

}  // namespace

long long TimeSeriesWriter::open_after_step(const std::string& path,
                                            std::vector<std::string> columns, long long step) {
  std::string header;
  for (std::size_t i = 0; i < columns.size(); ++i) header += (i ? "," : "") + columns[i];
  const long long dropped = cut_rows_after(path, header, static_cast<double>(step));
  if (dropped < 0) {
    open(path, std::move(columns));
    return 0;
  }
  columns_ = std::move(columns);
  file_.open(path, std::ios::out | std::ios::app);
  if (!file_) throw RunError(fmt::format("cannot append to '{}'", path));
  return dropped;
}

void TimeSeriesWriter::row(const std::vector<double>& values) {
  if (!file_.is_open()) return;
  if (values.size() != columns_.size())
    throw std::logic_error("timeseries row has a different number of values than columns");
  for (std::size_t i = 0; i < values.size(); ++i)
    file_ << (i ? "," : "") << fmt::format("{}", values[i]);
  file_ << '\n';
  if (!file_) throw RunError("cannot write timeseries.csv (disk full?)");
}

void TimeSeriesWriter::flush() {
  if (!file_.is_open()) return;
  file_.flush();
  if (!file_) throw RunError("cannot write timeseries.csv (disk full?)");
}

void CsvFile::open(const std::string& path, const std::string& header) {
  path_ = path;
  file_.open(path, std::ios::out | std::ios::trunc);
  if (!file_) throw RunError(fmt::format("cannot create '{}'", path));
  append(header);
}

long long CsvFile::open_after(const std::string& path, const std::string& header,
                              double first_field) {
  std::string columns = header;
  if (!columns.empty() && columns.back() == '\n') columns.pop_back();
  const long long dropped = cut_rows_after(path, columns, first_field);
  if (dropped < 0) {
    open(path, header);
    return 0;
  }
  path_ = path;
  file_.open(path, std::ios::out | std::ios::app);
  if (!file_) throw RunError(fmt::format("cannot append to '{}'", path));
  return dropped;
}

void CsvFile::append(const std::string& rows) {
  if (!file_.is_open()) return;
  file_ << rows << std::flush;  // rows are rare (dunes.csv): readable while the run goes on
  if (!file_) throw RunError(fmt::format("cannot write '{}' (disk full?)", path_));
}

void CsvFile::flush() {
  if (!file_.is_open()) return;
  file_.flush();
  if (!file_) throw RunError(fmt::format("cannot write '{}' (disk full?)", path_));
}

}  // namespace barchan
