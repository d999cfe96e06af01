#pragma once
/// @file
/// The one tick of every session: command → (body mapping) → physics → record. `deimos serve`,
/// `deimos sim`, the benches and the tests run it; they differ only in who commands the robot
/// (a Commander: the network's inputs, an operator script, the robot itself) and
/// in what they do with the result (broadcast a state, print events, measure).

#include <functional>
#include <span>
#include <string>
#include <vector>

#include "deimos/common/transform.h"
#include "deimos/embody/mapping.h"
#include "deimos/embody/scripted_operator.h"
#include "deimos/session/session.h"

namespace deimos::record {
class Recorder;
}

namespace deimos::session {

/// Who commands the robot in one tick, and what they say.
struct Command {
  enum class Source {
    kNone,      ///< nobody: the robot holds its pose, the world goes on (Session::Hold)
    kOperator,  ///< a person, through the body mapping (Session::Tick)
    kRobot,     ///< the robot itself: a base pose and a configuration (Session::Drive)
  };
  Source source = Source::kNone;
  embody::OperatorInput input;                       ///< kOperator
  RigidTransform X_WB = RigidTransform::Identity();  ///< kRobot: the base in the world
  std::vector<double> q;                             ///< kRobot: model configuration, robot.num_dofs()
};

/// The seam for "who commands the robot this tick". Implementations: the server's network
/// input, ScriptCommander below, the autonomous executor.
class Commander {
 public:
  virtual ~Commander() = default;
  /// Writes the command for the tick about to run (session.ticks() have run so far) into
  /// `command`, which holds the previous one (reuse its storage; do not allocate per tick).
  virtual void Next(const Session& session, Command& command) = 0;
  /// True when there is nothing more to command: Run() stops.
  virtual bool done() const = 0;
  /// Moves the notes this commander made since the last call (JSON or text, for the episode's
  /// `annotation` events) to the end of `out`. Default: none.
  virtual void TakeNotes(std::vector<std::string>& out) { (void)out; }
};

/// An operator script (embody::ScriptedOperator) as a Commander.
class ScriptCommander final : public Commander {
 public:
  explicit ScriptCommander(embody::ScriptedOperator& script) : script_(script) {}
  void Next(const Session& session, Command& command) override;
  bool done() const override { return script_.done(); }

 private:
  embody::ScriptedOperator& script_;
};

/// One tick of `session` as `command` says. When `recorder` is given and the robot was
/// commanded (not kNone), the tick's frame and events go to it, with `notes` as `annotation`
/// events at the tick's time. Throws what Session::Tick and Session::Drive throw.
void RunTick(Session& session, const Command& command, record::Recorder* recorder = nullptr,
             std::span<const std::string> notes = {});

/// A Commander that holds the robot still where it stands for `ticks` ticks (the world goes on:
/// what was put down settles), commanded by the robot itself, so that they are recorded.
class HoldCommander final : public Commander {
 public:
  explicit HoldCommander(int ticks) : left_(ticks) {}
  void Next(const Session& session, Command& command) override;
  bool done() const override { return left_ <= 0; }

 private:
  int left_;
};

/// What runs after every tick of Run: the session and what was commanded in it.
using AfterTick = std::function<void(const Session&, const Command&)>;

/// Ticks `session` until `commander` is done or `max_ticks` (< 0: no limit) have run (no wall
/// clock: as fast as the machine goes), recording into `recorder` when given with the notes the
/// commander takes (Commander::TakeNotes) as the tick's annotations; `after` runs after every
/// tick. The one loop of `deimos sim`, `act`, `demos generate`, `eval` and the benches. Returns
/// the number of ticks run.
int Run(Session& session, Commander& commander, record::Recorder* recorder = nullptr, const AfterTick& after = {},
        int max_ticks = -1);

}  // namespace deimos::session
