// deimos profile: a robot profile proposed from the URDF alone, with how sure each choice is.
#include <fstream>
#include <iostream>

#include "cli_common.h"
#include "deimos/embody/profile_guess.h"

namespace deimos::app {

namespace {

struct ProfileArgs {
  RobotArgs robot;
  std::filesystem::path out;
  bool json = false;
};

int Run(const ProfileArgs& args) {
  Diagnostics diagnostics;
  auto robot = LoadRobot(args.robot, diagnostics);
  if (!robot) {
    std::cerr << diagnostics.Format() << "deimos profile: " << args.robot.urdf.string() << " did not load\n";
    return 1;
  }
  auto proposed = embody::ProposeProfile(*robot);
  if (!proposed.ok()) {
    std::cerr << "deimos profile: " << args.robot.urdf.string() << ": " << proposed.error().message << "\n";
    return 1;
  }
  if (args.json) {
    Json findings = Json::array();
    for (const embody::ProfileFinding& f : proposed->findings) {
      findings.push_back({{"part", f.part}, {"choice", f.choice}, {"confidence", f.confidence}, {"why", f.why}});
    }
    std::cout << Json{{"robot", robot->name()}, {"findings", findings}, {"profile", Json::parse(proposed->json)}}.dump() << "\n";
  } else {
    std::cout << "deimos profile: " << robot->name() << " (" << args.robot.urdf.string() << ")\n";
    for (const embody::ProfileFinding& f : proposed->findings) {
      std::cout << "  " << f.part << ": " << f.choice << "  [" << f.confidence << ": " << f.why << "]\n";
    }
  }
  if (args.out.empty()) {
    if (!args.json) std::cout << "\n" << proposed->json;
    return 0;
  }
  std::ofstream file(args.out);
  file << proposed->json;
  if (!file.flush()) {
    std::cerr << "deimos profile: cannot write " << args.out.string() << "\n";
    return 1;
  }
  if (!args.json) std::cout << "wrote " << args.out.string() << "\n";
  return 0;
}

}  // namespace

void AddProfileCommand(CLI::App& app) {
  auto args = std::make_shared<ProfileArgs>();
  CLI::App* cmd = app.add_subcommand("profile", "Propose a robot profile from its URDF (arms, grippers, torso, head, base), saying how sure each choice is");
  AddRobotArgs(*cmd, args->robot);
  cmd->add_option("-o,--out", args->out, "write the profile here (default: print it after the findings)");
  cmd->add_flag("--json", args->json, "one JSON object: robot, findings [{part, choice, confidence, why}], profile");
  cmd->callback([args] { throw ExitCode{Run(*args)}; });
}

}  // namespace deimos::app
