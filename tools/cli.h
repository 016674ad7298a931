// Command-line plumbing shared by the tools: flags, mode selection, exit codes.
#ifndef MVFILTER_TOOLS_CLI_H_
#define MVFILTER_TOOLS_CLI_H_

#include <cstdlib>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "mvfilter/select.h"

namespace mvfilter {
namespace tools {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;   // an unexpected internal error
constexpr int kExitBadInput = 2;  // a bad file or argument; the message names it

// A usage error: exit 2 with the message and the usage text.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Splits argv into positional arguments and --flag [value] pairs. Flags listed in `switches`
// take no value.
struct Args {
  std::vector<std::string> positional;
  std::map<std::string, std::string> flags;

  Args(int argc, char** argv, const std::vector<std::string>& with_value,
       const std::vector<std::string>& switches);
  bool has(const std::string& flag) const { return flags.count(flag) > 0; }
  std::string get(const std::string& flag, const std::string& fallback = "") const;
  double number(const std::string& flag, double fallback) const;
};

// The main() of every tool: runs `run`, and maps exceptions to exit codes with one line on
// stderr ("NAME: message"): UsageError (and the usage text), FormatError and InvalidInput give 2,
// anything else 1.
int run_tool(const char* name, const char* usage, int (*run)(int, char**), int argc, char** argv);

// Options for --mode default|paper and the common stage flags: --epsilon PX, --lambda X,
// --seed N, --no-refine.
Options options_from_args(const Args& args);

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_CLI_H_
