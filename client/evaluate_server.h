// `shape-client evaluate DATASET` through the server: the same table as evaluate --local, with
// the server computing the features, the vocabulary and the rankings.
#pragma once

#include <iosfwd>

#include "evaluate_command.h"

namespace shape {

class Connection;

// Ingests the data set (its labels attached; already stored meshes are recognised), trains
// a vocabulary with the options' vocabulary, coding and pyramid settings, queries every shape
// by id against the whole collection and prints the same table as evaluate --local. Exit
// code 2 when the options ask for features other than the server's.
int runEvaluateServer(Connection& server, const EvaluateArgs& a, std::ostream& out,
                      std::ostream& err);

}  // namespace shape
