#include "experiments/cli/commands.h"

int main(int argc, char** argv) { return sg::cli::Main(argc, argv); }
