// The one error policy of expcap: a recoverable failure (missing or malformed file, bad video,
// no face, invalid option) is thrown as expcap::Error with a message a user can act on. The CLI
// catches it and prints it as one line with a non-zero exit. Broken invariants inside the code are
// programmer errors (assert / std::logic_error), not expcap::Error.
#pragma once

#include <stdexcept>
#include <string>

namespace expcap {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws Error(message) when condition is false; for validating user input and options.
void Require(bool condition, const std::string& message);

}  // namespace expcap
