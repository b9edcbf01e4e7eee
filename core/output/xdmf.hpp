// The pieces of the XDMF files that make HDF5 outputs open in ParaView (snapshots, window maps):
// a DataItem naming an HDF5 dataset, an Attribute around it, and a temporal collection of grids.
#pragma once

#include <fmt/format.h>

#include <string>

namespace barchan::xdmf {

// One XDMF DataItem naming an HDF5 dataset.
inline std::string data_item(const std::string& dims, const char* number_type, int precision,
                             const std::string& file, const char* dataset) {
  return fmt::format(
      "          <DataItem Dimensions=\"{}\" NumberType=\"{}\" Precision=\"{}\" Format=\"HDF\">"
      "{}:/{}</DataItem>\n",
      dims, number_type, precision, file, dataset);
}

inline std::string attribute(const char* name, const char* type, const char* centre,
                             const std::string& item) {
  return fmt::format(
      "        <Attribute Name=\"{}\" AttributeType=\"{}\" Center=\"{}\">\n{}        "
      "</Attribute>\n",
      name, type, centre, item);
}

inline std::string series(const char* name, const std::string& grids) {
  return fmt::format(
      "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n"
      "  <Domain>\n    <Grid Name=\"{}\" GridType=\"Collection\" CollectionType=\"Temporal\">\n"
      "{}    </Grid>\n  </Domain>\n</Xdmf>\n",
      name, grids);
}

}  // namespace barchan::xdmf
