// Archive: one description of a piece of state, visited by the checkpoint writer and the reader.
// A stateful class names each field once in `void serialize(Archive& a)`; saving reads the
// fields into a CheckpointWriter, loading overwrites them from a CheckpointReader, in the same
// order, so a field cannot be saved without being restored. Values that are derived on one side
// (a map written as sorted key and value vectors) are built before the call when saving() and
// applied after it when loading().
#pragma once

#include "core/io/checkpoint.hpp"

#include <string>
#include <vector>

namespace barchan {

class Archive {
 public:
  explicit Archive(CheckpointWriter& out) : out_(&out) {}
  explicit Archive(CheckpointReader& in) : in_(&in) {}

  bool saving() const { return out_ != nullptr; }
  bool loading() const { return in_ != nullptr; }
  // The checkpoint file being read (for error messages); empty when saving.
  std::string path() const { return in_ ? in_->path() : std::string(); }

  template <class T>
  void value(const std::string& name, T& v) {
    if (out_)
      out_->value(name, v);
    else
      v = in_->template value<T>(name);
  }
  template <class T>
  void values(const std::string& name, std::vector<T>& v) {
    if (out_)
      out_->values(name, v);
    else
      v = in_->template values<T>(name);
  }
  void text(const std::string& name, std::string& s) {
    if (out_)
      out_->text(name, s);
    else
      s = in_->text(name);
  }
  // Strings without newlines, stored as one text of lines.
  void lines(const std::string& name, std::vector<std::string>& lines);

  // A Kokkos View. Extents::follow: it takes the saved extents (reallocated, label kept; per-grain
  // data follows the grain count); Extents::fixed: a different shape is refused (a field on the
  // grid).
  enum class Extents { follow, fixed };
  template <class View>
  void view(const std::string& name, View& v, Extents extents = Extents::follow) {
    if (out_)
      out_->view(name, v);
    else
      in_->view(name, v, extents == Extents::fixed);
  }
  // A staggered velocity (anything with fields u, v, w on the grid) as name.u, .v, .w.
  template <class Velocity>
  void velocity(const std::string& name, Velocity& f) {
    view(name + ".u", f.u, Extents::fixed);
    view(name + ".v", f.v, Extents::fixed);
    view(name + ".w", f.w, Extents::fixed);
  }

 private:
  CheckpointWriter* out_ = nullptr;
  CheckpointReader* in_ = nullptr;
};

inline void Archive::lines(const std::string& name, std::vector<std::string>& lines) {
  std::string joined;
  if (out_)
    for (const std::string& l : lines) joined += l + "\n";
  text(name, joined);
  if (in_) {
    lines.clear();
    for (std::size_t at = 0, end; (end = joined.find('\n', at)) != std::string::npos; at = end + 1)
      lines.push_back(joined.substr(at, end - at));
  }
}

}  // namespace barchan
