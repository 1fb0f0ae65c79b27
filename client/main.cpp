// sindyrl: the reference client (see cli.hpp).
#include "cli.hpp"

int main(int argc, char** argv) { return sindyrl::RunCli(argc, argv); }
