// The run directory and the files in it: preparing DIR (refusing to overwrite results), writing a
// file atomically (temporary + rename, so a crash never leaves a torn file), and timeseries.csv.
#pragma once

#include <fstream>
#include <string>
#include <vector>

namespace barchan {

// Creates `dir` for a new run. An existing non-empty directory is refused unless `overwrite`, and
// even then only when it holds an earlier barchan run (summary.json or log.txt): nothing else is
// ever deleted. Throws InputError.
void prepare_output_directory(const std::string& dir, bool overwrite);

// Writes `content` to `path` through `path`.tmp and a rename (the temporary is removed when
// either fails). Throws RunError.
void write_file_atomically(const std::string& path, const std::string& content);

// timeseries.csv: a header of column names, then one row per call of `row`.
class TimeSeriesWriter {
 public:
  void open(const std::string& path, std::vector<std::string> columns);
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
  void append(const std::string& rows);  // whole lines; throws RunError on a full disk
  void flush();

 private:
  std::ofstream file_;
  std::string path_;
};

}  // namespace barchan
