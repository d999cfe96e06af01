#include "deimos/session/tick.h"

#include <nlohmann/json.hpp>

#include "deimos/record/recorder.h"
#include "deimos/record/store.h"
#include "deimos/session/recording.h"

namespace deimos::session {

void ScriptCommander::Next(const Session&, Command& command) {
  command.source = Command::Source::kOperator;
  command.input = script_.Next();
}

void RunTick(Session& session, const Command& command, record::Recorder* recorder, std::span<const std::string> notes) {
  switch (command.source) {
    case Command::Source::kNone: session.Hold(); break;
    case Command::Source::kOperator: session.Tick(command.input); break;
    case Command::Source::kRobot: session.Drive(command.X_WB, command.q); break;
  }
  if (!recorder || command.source == Command::Source::kNone) return;
  std::vector<record::EventRecord> events = EventsOf(session);
  const double t = session.world().time();
  for (const std::string& note : notes) {
    events.push_back({t, "annotation", note, "", 0, nlohmann::json{{"time", t}, {"event", "annotation"}, {"text", note}}.dump()});
  }
  // A robot-commanded tick has no person: its input is the empty one (nothing connected).
  static const embody::OperatorInput kNobody = [] {
    embody::OperatorInput in;
    in.headset_connected = false;
    return in;
  }();
  recorder->Add(FrameOf(session, command.source == Command::Source::kOperator ? command.input : kNobody), std::move(events));
}

void HoldCommander::Next(const Session& session, Command& command) {
  command.source = Command::Source::kRobot;
  command.X_WB = session.world().X_WB();
  const auto q = session.world().robot_q();
  command.q.assign(q.begin(), q.end());
  --left_;
}

int Run(Session& session, Commander& commander, record::Recorder* recorder, const AfterTick& after, int max_ticks) {
  Command command;
  std::vector<std::string> notes;
  int ticks = 0;
  while (!commander.done() && (max_ticks < 0 || ticks < max_ticks)) {
    commander.Next(session, command);
    notes.clear();
    commander.TakeNotes(notes);
    RunTick(session, command, recorder, notes);
    ++ticks;
    if (after) after(session, command);
  }
  return ticks;
}

}  // namespace deimos::session
