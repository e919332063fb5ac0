// Command-line flags of `supergseg`, shared by the subcommands; each subcommand lists the flags
// it takes, and a flag given to a subcommand that does not take it is an error.
#pragma once

#include <gflags/gflags.h>

DECLARE_string(out);
DECLARE_string(data);
DECLARE_string(run);
DECLARE_string(config);
DECLARE_string(preset);
DECLARE_int64(seed);
DECLARE_bool(overwrite);
DECLARE_int32(threads);
DECLARE_int32(stage);
DECLARE_string(text);
DECLARE_string(text_features);
DECLARE_int32(view);
DECLARE_string(size);
DECLARE_double(all_above);
DECLARE_string(export);
DECLARE_double(tau_ins);
DECLARE_double(tau_hier);
DECLARE_string(pixel);
DECLARE_string(level);
DECLARE_string(protocol);
DECLARE_string(layout);
DECLARE_string(ply);
DECLARE_bool(resume);
DECLARE_string(scenes);
DECLARE_string(seeds);
DECLARE_bool(dry_run);
DECLARE_string(backend);
DECLARE_string(partition);
DECLARE_string(time);
DECLARE_int32(cpus);
DECLARE_string(mem);
DECLARE_string(step);
DECLARE_bool(merge);

namespace sg::cli {

// Whether the command line set the flag (rather than its default applying).
inline bool FlagGiven(const char* name) {
  return !gflags::GetCommandLineFlagInfoOrDie(name).is_default;
}

}  // namespace sg::cli
