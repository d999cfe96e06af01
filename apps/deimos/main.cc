// The `deimos` command line.
#include <CLI/CLI.hpp>

#include <iostream>

#include "cli_common.h"
#include "learn_common.h"

int main(int argc, char** argv) {
  CLI::App app{"Deimos: spend a day inside a robot's body in VR and record what it does"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("deimos ") + DEIMOS_VERSION);
  deimos::app::AddInspectCommand(app);
  deimos::app::AddProfileCommand(app);
  deimos::app::AddSimplifyCommand(app);
  deimos::app::AddExportCommand(app);
  deimos::app::AddServeCommand(app);
  deimos::app::AddSimCommand(app);
  deimos::app::AddWorldCommand(app);
  deimos::app::AddEpisodesCommand(app);
  deimos::app::AddLearnCommands(app);
  deimos::app::AddEvalCommand(app);
  deimos::app::AddBenchCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  } catch (const deimos::app::ExitCode& e) {
    return e.code;
  } catch (const std::exception& e) {
    std::cerr << "deimos: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
