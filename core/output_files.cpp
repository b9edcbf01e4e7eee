// Output directory handling, atomic writes and the CSV time series (see output_files.hpp).
#include "core/output_files.hpp"

#include "core/errors.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <system_error>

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
  // Probe writability now rather than after the first hour of a run.
  const fs::path probe = fs::path(dir) / ".barchan_write_probe";
  {
    std::ofstream out(probe);
    if (!out) throw InputError(fmt::format("output directory '{}' is not writable", dir));
  }
  fs::remove(probe, ec);
}

void write_file_atomically(const std::string& path, const std::string& content) {
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << content;
    out.flush();
    if (!out) {
      std::error_code ignored;
      fs::remove(temporary, ignored);  // no torn file is left behind
      throw RunError(
          fmt::format("cannot write '{}' (disk full or directory not writable?)", temporary));
    }
  }
  std::error_code ec;
  fs::rename(temporary, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw RunError(fmt::format("cannot rename '{}' to '{}': {}", temporary, path, ec.message()));
  }
}

void TimeSeriesWriter::open(const std::string& path, std::vector<std::string> columns) {
  columns_ = std::move(columns);
  file_.open(path, std::ios::out | std::ios::trunc);
  if (!file_) throw RunError(fmt::format("cannot create '{}'", path));
  for (std::size_t i = 0; i < columns_.size(); ++i) file_ << (i ? "," : "") << columns_[i];
  file_ << '\n';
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
