#include "retrieval/dataset.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "mesh/read_mesh.h"
#include "util/error.h"

namespace fs = std::filesystem;

namespace shape {
namespace {

// Sort key: the number in T<id> when there is one, so T2 comes before T10.
std::pair<long, std::string> sortKey(const std::string& name) {
  const std::string stem = fs::path(name).stem().string();
  size_t i = 0;
  while (i < stem.size() && !std::isdigit(static_cast<unsigned char>(stem[i]))) ++i;
  if (i < stem.size() && stem.find_first_not_of("0123456789", i) == std::string::npos)
    return {std::stol(stem.substr(i)), stem};
  return {-1, name};
}

}  // namespace

namespace {

struct TsvRow {
  int line;
  std::string name, label;
};

// The rows of a labels.tsv ("name TAB class"; blank lines and # comments skipped).
std::vector<TsvRow> readTsv(const std::string& path) {
  std::ifstream in(path);
  std::vector<TsvRow> rows;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const size_t tab = line.find('\t');
    if (tab == std::string::npos || tab == 0 || tab + 1 >= line.size())
      throw Error(ErrorCode::kInvalidArgument, "'" + path + "' line " + std::to_string(line_no) +
                                                   ": expected '<file name> TAB <class>'");
    rows.push_back({line_no, line.substr(0, tab), line.substr(tab + 1)});
  }
  return rows;
}

}  // namespace

std::vector<std::pair<std::string, std::string>> readClaFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::kNotFound, "cannot open classification file '" + path + "'");
  auto bad = [&](const std::string& why) {
    return Error(ErrorCode::kInvalidArgument, "'" + path + "' is not a valid .cla file: " + why);
  };
  std::string magic;
  int version = 0, classes = 0, models = 0;
  if (!(in >> magic >> version) || magic != "PSB") throw bad("no 'PSB 1' header");
  if (!(in >> classes >> models) || classes < 0 || models < 0) throw bad("no class/model counts");
  std::vector<std::pair<std::string, std::string>> out;
  for (int c = 0; c < classes; ++c) {
    std::string name, parent;
    int count = 0;
    if (!(in >> name >> parent >> count) || count < 0)
      throw bad("class " + std::to_string(c + 1) + " header is truncated");
    for (int m = 0; m < count; ++m) {
      std::string id;
      if (!(in >> id)) throw bad("class '" + name + "' lists fewer models than it announces");
      out.emplace_back(id, name);
    }
  }
  if (static_cast<int>(out.size()) != models)
    throw bad("announces " + std::to_string(models) + " models but lists " +
              std::to_string(out.size()));
  return out;
}

std::string folderLabelFile(const std::string& folder) {
  const fs::path tsv = fs::path(folder) / "labels.tsv";
  if (fs::exists(tsv)) return tsv.string();
  std::string cla;
  for (const auto& e : fs::directory_iterator(folder))
    if (e.path().extension() == ".cla") cla = e.path().string();
  return cla;
}

Dataset readDataset(const std::string& folder, const std::string& labels_file) {
  const fs::path root(folder);
  if (!fs::is_directory(root))
    throw Error(ErrorCode::kNotFound, "data set folder '" + folder + "' does not exist");
  const fs::path mesh_dir = fs::is_directory(root / "meshes") ? root / "meshes" : root;
  std::map<std::string, std::string> files;  // file name -> path
  std::map<std::string, std::string> by_stem;
  for (const auto& e : fs::directory_iterator(mesh_dir)) {
    if (!e.is_regular_file() || formatFromPath(e.path().string()).empty()) continue;
    files[e.path().filename().string()] = e.path().string();
    by_stem[e.path().stem().string()] = e.path().filename().string();
  }
  fs::path label_path;
  if (!labels_file.empty()) {
    label_path = labels_file;
    if (!fs::exists(label_path)) label_path = root / labels_file;
    if (!fs::exists(label_path))
      throw Error(ErrorCode::kNotFound, "label file '" + labels_file + "' does not exist");
  } else {
    label_path = folderLabelFile(folder);
    if (label_path.empty())
      throw Error(ErrorCode::kNotFound,
                  "data set '" + folder + "' has neither labels.tsv nor a .cla file");
  }

  std::vector<std::pair<std::string, std::string>> pairs;  // file name, class
  if (label_path.extension() == ".cla") {
    for (const auto& [id, cls] : readClaFile(label_path.string())) {
      const std::string stem = "T" + id;
      auto it = by_stem.find(stem);
      if (it == by_stem.end()) it = by_stem.find(id);
      if (it == by_stem.end())
        throw Error(ErrorCode::kNotFound, "'" + label_path.string() + "' lists model " + id +
                                              " but no mesh T" + id + ".* is in '" +
                                              mesh_dir.string() + "'");
      pairs.emplace_back(it->second, cls);
    }
  } else {
    for (const TsvRow& row : readTsv(label_path.string())) {
      const int line_no = row.line;
      const std::string& name = row.name;
      const std::string& cls = row.label;
      if (!files.count(name))
        throw Error(ErrorCode::kNotFound, "'" + label_path.string() + "' line " +
                                              std::to_string(line_no) + " names '" + name +
                                              "', which is not in '" + mesh_dir.string() + "'");
      pairs.emplace_back(name, cls);
    }
  }

  Dataset ds;
  ds.root = root.string();
  ds.label_source = label_path.string();
  std::map<std::string, int> class_index;
  std::set<std::string> labelled;
  for (const auto& [name, cls] : pairs) {
    if (!labelled.insert(name).second)
      throw Error(ErrorCode::kInvalidArgument,
                  "'" + name + "' is labelled twice in '" + label_path.string() + "'");
    auto it = class_index.find(cls);
    if (it == class_index.end()) {
      it = class_index.emplace(cls, static_cast<int>(ds.classes.size())).first;
      ds.classes.push_back(cls);
    }
    ds.items.push_back({files.at(name), name, it->second});
  }
  for (const auto& [name, path] : files)
    if (!labelled.count(name))
      throw Error(ErrorCode::kInvalidArgument,
                  "mesh '" + path + "' has no label in '" + label_path.string() + "'");
  if (ds.items.empty()) throw Error(ErrorCode::kNotFound, "data set '" + folder + "' is empty");
  std::sort(ds.items.begin(), ds.items.end(), [](const DatasetItem& a, const DatasetItem& b) {
    return sortKey(a.name) < sortKey(b.name);
  });
  return ds;
}

std::map<std::string, std::string> readLabelMap(const std::string& path) {
  if (!fs::exists(path))
    throw Error(ErrorCode::kNotFound, "label file '" + path + "' does not exist");
  std::map<std::string, std::string> out;
  if (fs::path(path).extension() == ".cla") {
    for (const auto& [id, cls] : readClaFile(path)) {
      out["T" + id] = cls;
      out[id] = cls;
    }
    return out;
  }
  for (const TsvRow& row : readTsv(path)) out[row.name] = row.label;
  return out;
}

std::string labelOfFile(const std::map<std::string, std::string>& labels, const std::string& path) {
  const fs::path p(path);
  for (const std::string& key : {p.filename().string(), p.stem().string()}) {
    auto it = labels.find(key);
    if (it != labels.end()) return it->second;
  }
  return "";
}

}  // namespace shape
