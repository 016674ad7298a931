// Command-line plumbing shared by the tools (CLI11): the flags of select()'s options, parsing,
// and exit codes.
#ifndef MVFILTER_TOOLS_CLI_H_
#define MVFILTER_TOOLS_CLI_H_

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "mvfilter/select.h"

namespace mvfilter {
namespace tools {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;       // an unexpected internal error
constexpr int kExitBadInput = 2;      // a bad file or argument; the message names it
constexpr int kExitTargetMissed = 3;  // mvfilter_evaluate --targets: a target was not met

// A usage error: exit 2 with the message and a pointer to --help.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The flags that set select()'s options: --mode, --epsilon, --lambda, --seed, --no-refine,
// --rival.
struct SelectFlags {
  std::string mode = "default";
  double epsilon_px = std::numeric_limits<double>::quiet_NaN();  // NaN: the mode's
  double lambda = std::numeric_limits<double>::quiet_NaN();      // NaN: the mode's policy
  std::uint64_t seed = 0;
  bool no_refine = false;
  double rival_share = 0.0;                                            // Options::rival_share
  double calibrated_share = std::numeric_limits<double>::quiet_NaN();  // NaN: the mode's
  double noise_k = std::numeric_limits<double>::quiet_NaN();           // NaN: the mode's
  double depth_sigmas = std::numeric_limits<double>::quiet_NaN();      // NaN: the mode's
  double noise_share = std::numeric_limits<double>::quiet_NaN();       // NaN: the mode's
  double final_epsilon_px = std::numeric_limits<double>::quiet_NaN();  // NaN: the mode's
  std::string focal;  // Options::focal.mode: given, estimate or auto; empty: the mode's
  // MotionVectorOptions::rotation_uncertainty: on or off; empty: the mode's
  std::string rotation_uncertainty;
};
void add_select_flags(CLI::App* app, SelectFlags* flags);

// The options of `mode` ("default" or "paper") with the other flags applied; `default_mode`
// stands for the default mode's options (a Sequence has its own, SequenceOptions::select).
// Throws UsageError when they are invalid.
Options options_from_flags(const SelectFlags& flags, const std::string& mode,
                           const Options& default_mode = Options());
inline Options options_from_flags(const SelectFlags& flags) {
  return options_from_flags(flags, flags.mode);
}

// Parses argv into `app`. --help prints the help and ends the tool with exit 0; a parse error
// throws UsageError.
void parse(CLI::App& app, int argc, char** argv);

// The main() of every tool: runs `run`, and maps exceptions to exit codes with one line on
// stderr ("NAME: message"): UsageError, FormatError and InvalidInput give 2, anything else 1.
int run_tool(const char* name, int (*run)(int, char**), int argc, char** argv);

// Milliseconds of wall time since `start`.
inline double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace tools
}  // namespace mvfilter

#endif  // MVFILTER_TOOLS_CLI_H_
