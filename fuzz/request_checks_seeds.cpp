// seed_fuzz_request_checks FOLDER: writes one valid request of every kind fuzz_request_checks
// decodes (first byte: the kind, as in request_checks_fuzz.cpp; then the message's wire
// form), a few with a small mesh, into FOLDER. scripts/fuzz.sh runs it before fuzzing.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "shape_retrieval.pb.h"

namespace {

const char* kTetrahedron =
    "OFF\n4 4 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
int written = 0;

void seed(const std::filesystem::path& dir, const std::string& name, int kind,
          const google::protobuf::MessageLite& m) {
  std::ofstream o(dir / name, std::ios::binary);
  o.put(static_cast<char>(kind));
  o << m.SerializeAsString();
  ++written;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: seed_fuzz_request_checks FOLDER\n";
    return 2;
  }
  const std::filesystem::path dir(argv[1]);
  std::filesystem::create_directories(dir);
  using namespace shape::v1;
  IngestChunk ingest;
  ingest.mutable_header()->set_name("t.off");
  ingest.mutable_header()->set_label("tet");
  (*ingest.mutable_header()->mutable_metadata())["k"] = "v";
  ingest.set_data(kTetrahedron);
  seed(dir, "ingest", 0, ingest);
  QueryRequest by_mesh;
  by_mesh.set_mesh(kTetrahedron);
  by_mesh.set_format("off");
  by_mesh.set_top_k(5);
  seed(dir, "query-mesh", 1, by_mesh);
  QueryRequest by_id;
  by_id.set_id(3);
  seed(dir, "query-id", 1, by_id);
  TrainRequest train;
  train.set_vocabulary_size(16);
  train.set_coding("soft");
  train.set_levels(2);
  train.set_combine("sum");
  train.set_distance("chi2");
  train.set_restarts(2);
  seed(dir, "train", 2, train);
  RegisterRequest reg;
  reg.set_id(1);
  reg.set_vertex(2);
  reg.mutable_fsg()->add_scales(0.1);
  reg.mutable_fsg()->set_samples(12);
  reg.mutable_fsg()->set_eigenpairs(50);
  seed(dir, "register", 3, reg);
  CorrespondRequest cor;
  cor.set_id_a(1);
  cor.set_id_b(2);
  cor.set_points(20);
  seed(dir, "correspond", 4, cor);
  cor.set_dense(true);
  seed(dir, "correspond-dense", 4, cor);
  cor.set_by_descriptor(true);  // refused: by_descriptor is for sparse matches
  seed(dir, "correspond-dense-by-descriptor", 4, cor);
  SegmentRequest seg;
  seg.set_id(1);
  seg.set_k(5);
  seg.set_coordinate_weight(0.5);
  seed(dir, "segment", 5, seg);
  ListRequest list;
  list.set_page_size(50);
  list.set_label("tet");
  seed(dir, "list", 6, list);
  DeleteRequest del;
  del.set_id(9);
  seed(dir, "delete", 7, del);
  std::cout << "seed_fuzz_request_checks: " << written << " seeds in " << dir.string() << "\n";
  return 0;
}
