// Table-driven names for enums: one table per enum, {value, "name"} pairs, gives both the
// parser and the name function, so the two never disagree.
//
//   constexpr EnumName<Coding> kCodingNames[] = {{Coding::kHard, "hard"}, ...};
//   Coding parseCoding(const std::string& s) { return parseEnum(kCodingNames, s, "coding"); }
//   const char* codingName(Coding c) { return enumName(kCodingNames, c); }
#pragma once

#include <cstddef>
#include <string>

#include "util/error.h"

namespace shape {

template <class E>
struct EnumName {
  E value;
  const char* name;
};

// "a, b or c": the names of a table, for messages and --help.
template <class E, std::size_t N>
std::string enumNameList(const EnumName<E> (&table)[N]) {
  std::string out;
  for (std::size_t i = 0; i < N; ++i)
    out += std::string(i == 0 ? "" : (i + 1 == N ? " or " : ", ")) + table[i].name;
  return out;
}

// The value named `name`; throws Error(kInvalidArgument) "unknown <what> '<name>' (use ...)".
template <class E, std::size_t N>
E parseEnum(const EnumName<E> (&table)[N], const std::string& name, const char* what) {
  for (const EnumName<E>& e : table)
    if (name == e.name) return e.value;
  throw Error(ErrorCode::kInvalidArgument,
              std::string("unknown ") + what + " '" + name + "' (use " + enumNameList(table) + ")");
}

// The name of `value` (every enumerator has one row; an out-of-range value gets "?").
template <class E, std::size_t N>
const char* enumName(const EnumName<E> (&table)[N], E value) {
  for (const EnumName<E>& e : table)
    if (e.value == value) return e.name;
  return "?";
}

}  // namespace shape
