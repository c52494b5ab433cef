#pragma once
//! \file Error hierarchy shared by all brainmatch modules (house style, rule 7).
#include <stdexcept>
#include <string>

namespace brainmatch {

//! Input data or an option is not acceptable; the message says what and what to do.
class InvalidInputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

//! A file could not be read or written.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! A mesh does not have the topology an algorithm needs (e.g. not a closed manifold).
class TopologyError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

//! A numerical solver did not reach a usable solution.
class SolverError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace brainmatch
