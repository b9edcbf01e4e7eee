// The run directory and the files in it: preparing DIR (refusing to overwrite results), writing a
// file atomically (temporary + fsync + rename, so a crash never leaves a torn file), and
// timeseries.csv.
#pragma once

#include <cstddef>
#include <fstream>
#include <string>
#include <vector>

namespace barchan {

// Creates `dir` for a new run. An existing non-empty directory is refused unless `overwrite`, and
// even then only when it holds an earlier barchan run (summary.json or log.txt): nothing else is
// ever deleted. Throws InputError.
void prepare_output_directory(const std::string& dir, bool overwrite);

// A file written in pieces that appears at `path` whole or not at all: the bytes go to `path`.tmp,
// commit() flushes them to the disk (fsync), renames the temporary over `path` and syncs the
// directory. Destroyed without commit(), the temporary is removed and `path` is untouched. Every
// failing write, fsync or rename (disk full, directory not writable) throws RunError naming the
// file.
class AtomicFile {
 public:
  explicit AtomicFile(const std::string& path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  void write(const void* data, std::size_t bytes);
  // With `previous`, the file `path` held so far (if any) is renamed to `previous` first.
  void commit(const std::string& previous = "");

 private:
  std::string path_, temporary_;
  int fd_ = -1;
};

// Throws InputError when no file can be created in the existing directory `dir`.
void check_writable(const std::string& dir);

// Writes `content` to `path` through an AtomicFile. Throws RunError.
void write_file_atomically(const std::string& path, const std::string& content);

// timeseries.csv: a header of column names, then one row per call of `row`.
class TimeSeriesWriter {
 public:
  void open(const std::string& path, std::vector<std::string> columns);
  // Continues the series in `path` after `step` (a resumed run): the rows of later steps, which
  // the resumed run writes again, are cut off (the file is shortened to its rows up to `step`),
  // then rows are appended. A missing file starts afresh; a header other than `columns` throws
  // InputError. Returns how many rows were dropped.
  long long open_after_step(const std::string& path, std::vector<std::string> columns,
                            long long step);
  void row(const std::vector<double>& values);
  void flush();  // at the end of a run and at checkpoints; throws RunError on a full disk

 private:
  std::ofstream file_;
  std::vector<std::string> columns_;
};

// A CSV file of text rows (dunes.csv): the header when opened, rows appended and flushed as they
// come, so the file can be read during the run.
class CsvFile {
 public:
  void open(const std::string& path, const std::string& header);  // throws RunError
  // Continues `path` after the rows whose first field is at most `first_field` (a resumed run):
  // later rows are cut off, as TimeSeriesWriter::open_after_step does. Returns the rows dropped.
  long long open_after(const std::string& path, const std::string& header, double first_field);
  void append(const std::string& rows);  // whole lines; throws RunError on a full disk
  void flush();

 private:
  std::ofstream file_;
  std::string path_;
};

}  // namespace barchan
