// Labelled data sets: a folder of meshes with either a labels.tsv (file name TAB class) or a
// Princeton .cla file (SHREC layout: T<id>.<ext> meshes plus test.cla). Meshes may sit in the
// folder itself or in its meshes/ subfolder.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace shape {

struct DatasetItem {
  std::string path;  // the mesh file
  std::string name;  // its file name
  int label = -1;    // index into Dataset::classes
};

struct Dataset {
  std::string root;
  std::vector<DatasetItem> items;    // sorted by the shape's id (T<id>) or file name
  std::vector<std::string> classes;  // in order of first appearance in the label file
  std::string label_source;          // the labels.tsv or .cla file used
};

// Reads a data set folder; `labels_file` names the label file explicitly (labels.tsv or
// *.cla), else labels.tsv is preferred, then the single *.cla file. Throws
// Error(kNotFound) naming a missing mesh or label file, Error(kInvalidArgument) naming a
// mesh with no label, a label for an unknown file, or a malformed label file.
Dataset readDataset(const std::string& folder, const std::string& labels_file = "");

// The label file of a data set folder: its labels.tsv, else its .cla file (the last one the
// directory lists when there are several); "" when it has neither.
std::string folderLabelFile(const std::string& folder);

// Parses a Princeton .cla file into (model id, class name) pairs.
std::vector<std::pair<std::string, std::string>> readClaFile(const std::string& path);

// Labels of a labels.tsv (file name -> class) or a .cla file ("T<id>" and "<id>" -> class),
// for labelling files outside a data set folder. Throws Error(kNotFound / kInvalidArgument).
std::map<std::string, std::string> readLabelMap(const std::string& path);

// The label of a mesh file in such a map: by its file name, else its stem; "" when neither
// is listed.
std::string labelOfFile(const std::map<std::string, std::string>& labels, const std::string& path);

}  // namespace shape
