// SHREC / Princeton Shape Benchmark retrieval measures (SPEC §5). Every shape is a query;
// the query is excluded from its own ranked list; ties keep the lower shape index first.
#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

namespace shape {

struct Scores {
  double nn = 0, ft = 0, st = 0, e = 0, dcg = 0;
};

struct RetrievalReport {
  Scores overall;                           // mean over all queries (micro average)
  std::map<std::string, Scores> per_class;  // mean over the queries of each class
  std::vector<double> recall;               // 0.05, 0.10, ..., 1.0
  std::vector<double> precision;            // mean precision at each recall level
  std::vector<Scores> per_query;
};

// Indices of every shape but q, by increasing D(q, ·), ties by index.
std::vector<int> rankQuery(const Eigen::MatrixXd& D, int q);

// Scores of one ranked list (query excluded) given whether each entry is relevant, for a
// query with `relevant` relevant shapes in the collection.
Scores scoreRanking(const std::vector<bool>& is_relevant, int relevant);

// Precision at recall 0.05 .. 1.0 (20 levels) of one ranked list: at level R, the precision
// at the rank where ceil(R · relevant) relevant shapes have been retrieved.
std::vector<double> precisionAtRecall(const std::vector<bool>& is_relevant, int relevant);

// D: N by N distances; labels[i] indexes class_names. Classes of one shape give no relevant
// results and are skipped from the averages (they have no relevant set).
RetrievalReport evaluateRetrieval(const Eigen::MatrixXd& D, const std::vector<int>& labels,
                                  const std::vector<std::string>& class_names);

}  // namespace shape
