#include "retrieval/measures.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "util/error.h"

namespace shape {

std::vector<int> rankQuery(const Eigen::MatrixXd& D, int q) {
  std::vector<int> order;
  order.reserve(D.cols() - 1);
  for (int i = 0; i < D.cols(); ++i)
    if (i != q) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return D(q, a) < D(q, b); });
  return order;
}

Scores scoreRanking(const std::vector<bool>& rel, int c) {
  Scores s;
  if (c <= 0 || rel.empty()) return s;
  s.nn = rel[0] ? 1 : 0;
  int in_c = 0, in_2c = 0, in_32 = 0;
  double dcg = 0;
  for (size_t i = 0; i < rel.size(); ++i) {
    if (!rel[i]) continue;
    if (static_cast<int>(i) < c) ++in_c;
    if (static_cast<int>(i) < 2 * c) ++in_2c;
    if (i < 32) ++in_32;
    dcg += i == 0 ? 1.0 : 1.0 / std::log2(double(i + 1));
  }
  double ideal = 1;
  for (int i = 2; i <= c; ++i) ideal += 1.0 / std::log2(double(i));
  s.ft = double(in_c) / c;
  s.st = double(in_2c) / c;
  s.e = 2.0 * in_32 / (c + 32);
  s.dcg = dcg / ideal;
  return s;
}

std::vector<double> precisionAtRecall(const std::vector<bool>& rel, int c) {
  std::vector<double> p(20, 0.0);
  if (c <= 0) return p;
  std::vector<int> rank_of_hit;  // 1-based rank of the j-th relevant result
  for (size_t i = 0; i < rel.size(); ++i)
    if (rel[i]) rank_of_hit.push_back(static_cast<int>(i) + 1);
  for (int level = 1; level <= 20; ++level) {
    const int need = static_cast<int>(std::ceil(level * 0.05 * c - 1e-9));
    if (need >= 1 && need <= static_cast<int>(rank_of_hit.size()))
      p[level - 1] = double(need) / rank_of_hit[need - 1];
  }
  return p;
}

RetrievalReport evaluateRetrieval(const Eigen::MatrixXd& D, const std::vector<int>& labels,
                                  const std::vector<std::string>& class_names) {
  const int N = static_cast<int>(D.rows());
  if (D.cols() != N || static_cast<int>(labels.size()) != N)
    throw Error(ErrorCode::kInvalidArgument, "distance matrix and labels differ in size");
  std::vector<int> class_size(class_names.size(), 0);
  for (int l : labels) ++class_size.at(l);
  RetrievalReport rep;
  rep.per_query.resize(N);
  rep.precision.assign(20, 0.0);
  for (int i = 1; i <= 20; ++i) rep.recall.push_back(0.05 * i);
  std::vector<int> counted(class_names.size(), 0);
  std::vector<Scores> sums(class_names.size());
  int queries = 0;
  for (int q = 0; q < N; ++q) {
    const int c = class_size[labels[q]] - 1;
    if (c <= 0) continue;
    const std::vector<int> order = rankQuery(D, q);
    std::vector<bool> rel(order.size());
    for (size_t i = 0; i < order.size(); ++i) rel[i] = labels[order[i]] == labels[q];
    const Scores s = scoreRanking(rel, c);
    rep.per_query[q] = s;
    const auto pr = precisionAtRecall(rel, c);
    for (int i = 0; i < 20; ++i) rep.precision[i] += pr[i];
    Scores& cs = sums[labels[q]];
    cs.nn += s.nn, cs.ft += s.ft, cs.st += s.st, cs.e += s.e, cs.dcg += s.dcg;
    rep.overall.nn += s.nn, rep.overall.ft += s.ft, rep.overall.st += s.st, rep.overall.e += s.e,
        rep.overall.dcg += s.dcg;
    ++counted[labels[q]];
    ++queries;
  }
  if (queries == 0) return rep;
  auto scale = [](Scores& s, double f) { s.nn *= f, s.ft *= f, s.st *= f, s.e *= f, s.dcg *= f; };
  scale(rep.overall, 1.0 / queries);
  for (double& p : rep.precision) p /= queries;
  for (size_t c = 0; c < class_names.size(); ++c)
    if (counted[c] > 0) {
      scale(sums[c], 1.0 / counted[c]);
      rep.per_class[class_names[c]] = sums[c];
    }
  return rep;
}

}  // namespace shape
