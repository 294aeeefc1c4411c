// The collection's handling of queries by mesh at another resolution than its shapes.
#include "collection/collection.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "mesh/primitives.h"
#include "test_util.h"

namespace shape {
namespace {

// Three classes of capsules, four poses each, meshed coarsely (182 to 317 vertices: 21 to 38
// eigenpairs, median 532 faces); a query is a pose of class 1 meshed like them and split into
// 16 times the faces (3,538 vertices: 150 eigenpairs, the cap), the same surface.
TEST(Collection, AFinerQueryIsComparedAtTheCollectionsResolution) {
  test::TempDir dir("query-resolution");
  CollectionOptions options;
  options.pipeline.vocabulary.size = 16;
  options.pipeline.vocabulary.restarts = 1;
  options.pipeline.local_scale = 4;
  options.pipeline.diffusion.neighbours = 0;
  // Extraction as an extraction worker does it, counted.
  int extractions = 0;
  options.extractor = [&](const IngestInput& in, const Cancellation& cancel) {
    ++extractions;
    return extractShape(in.bytes, in.format, in.name, options.pipeline, {}, false, cancel,
                        in.query_collection);
  };
  const double radius[3] = {0.2, 0.45, 0.7}, length[3] = {3.0, 1.2, 0.2};
  auto pose = [&](int k, int p) {
    return bendMesh(capsule(radius[k], length[k], 12 + p, 16 + 2 * p), length[k] / 2, 0.5 * p, 0.6);
  };
  Collection c(dir.file("c.db"), options);
  std::vector<int> faces;
  for (int k = 0; k < 3; ++k)
    for (int p = 0; p < 4; ++p) {
      const IngestResult r = c.ingest({"T" + std::to_string(4 * k + p) + ".off",
                                       "off",
                                       "class" + std::to_string(k),
                                       {},
                                       test::offBytes(pose(k, p)),
                                       {}});
      faces.push_back(r.faces);
    }
  c.train({});
  const Mesh fine = test::subdivided(
      test::subdivided(bendMesh(capsule(radius[1], length[1], 13, 18), length[1] / 2, 0.25, 0.6)));
  const std::string bytes = test::offBytes(fine);
  ASSERT_EQ(extractions, 12);
  const QueryResult met = c.queryByMesh(bytes, "off", 12);
  const QueryResult sent = c.queryByMesh(bytes, "off", 12, false, true);
  EXPECT_EQ(extractions, 14);
  std::nth_element(faces.begin(), faces.begin() + 6, faces.end());
  EXPECT_EQ(met.query_simplified_from, fine.numFaces());
  EXPECT_LE(met.query_faces, faces[6]);
  EXPECT_GE(met.query_faces, faces[6] * 9 / 10);
  EXPECT_EQ(sent.query_simplified_from, 0);
  EXPECT_EQ(sent.query_faces, fine.numFaces());
  // Both find class 1 first here (the classes differ a lot), but at its own resolution the
  // query's signatures have other scales: as sent it is over four times as far from its
  // nearest classmate (1.74 against 0.39), and the margin to the nearest other class (its
  // distance over the classmate's) shrinks from 9.7 to 2.7.
  auto nearest = [](const QueryResult& r, bool same) {
    for (const QueryMatch& m : r.matches)
      if ((m.label == "class1") == same) return m.distance;
    return -1.0;
  };
  ASSERT_EQ(met.matches.size(), 12u);
  ASSERT_EQ(sent.matches.size(), 12u);
  EXPECT_EQ(met.matches[0].label, "class1");
  EXPECT_LT(nearest(met, true), 0.5 * nearest(sent, true));
  EXPECT_GT(nearest(met, false) / nearest(met, true),
            2 * nearest(sent, false) / nearest(sent, true));

  // Once stored, the same bytes are that shape, ranked by its stored features (not extracted
  // again): it comes first, at 0.
  const IngestResult stored = c.ingest({"fine.off", "off", "class1", {}, bytes, {}});
  EXPECT_EQ(stored.faces, fine.numFaces());
  EXPECT_EQ(extractions, 15);
  const QueryResult again = c.queryByMesh(bytes, "off", 3);
  EXPECT_EQ(extractions, 15);
  EXPECT_EQ(again.query_simplified_from, 0);
  EXPECT_EQ(again.query_faces, fine.numFaces());
  ASSERT_FALSE(again.matches.empty());
  EXPECT_EQ(again.matches[0].id, stored.id);
  EXPECT_EQ(again.matches[0].distance, 0.0);
}

}  // namespace
}  // namespace shape
