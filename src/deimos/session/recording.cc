#include "deimos/session/recording.h"

#include <chrono>

namespace deimos::session {

namespace {

record::Pose7 Pose(const RigidTransform& X) {
  const Eigen::Quaterniond q(X.linear());
  return {X.translation().x(), X.translation().y(), X.translation().z(), q.x(), q.y(), q.z(), q.w()};
}

void Append(std::vector<double>& out, const RigidTransform& X) {
  const record::Pose7 p = Pose(X);
  out.insert(out.end(), p.begin(), p.end());
}

}  // namespace

record::EpisodeInfo EpisodeInfoOf(const Session& session, const std::string& task, const std::string& software) {
  const model::RobotModel& robot = session.mapping().robot();
  const sim::WorldModel& world = session.sim_model().world();
  record::EpisodeInfo info;
  info.robot = robot.name();
  info.profile = session.mapping().profile().source.string();
  info.world = world.name;
  info.task = task;
  info.software = software;
  info.rate = session.rate();
  info.started = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  for (const model::Dof& d : robot.dofs()) info.dofs.push_back(d.name);
  for (const model::Link& l : robot.links()) info.links.push_back(l.name);
  for (const sim::WorldObject& o : world.objects) info.objects.push_back(o.name);
  for (const model::Dof& d : world.furniture->dofs()) info.furniture_dofs.push_back(d.name);
  for (const embody::ArmProfile& a : session.mapping().profile().arms) info.arms.push_back(a.name);
  info.robot_urdf = robot.source().string();
  if (!world.source.empty()) {
    std::error_code ec;
    const std::filesystem::path file = std::filesystem::absolute(world.source, ec);
    info.world_file = (ec ? world.source : file).lexically_normal().string();
  }
  info.world_hash = world.content_hash;
  info.calibration = session.CalibrationJson();
  return info;
}

std::vector<double> FlattenInput(const embody::OperatorInput& in) {
  std::vector<double> v;
  v.reserve(37);
  Append(v, in.X_SH);
  for (const embody::ControllerInput& c : in.hands) {
    v.push_back(c.connected ? 1 : 0);
    Append(v, c.X_SG);
    v.push_back(c.trigger);
    v.push_back(c.grip);
    v.push_back(c.thumbstick.x());
    v.push_back(c.thumbstick.y());
    v.push_back(c.button_a ? 1 : 0);
    v.push_back(c.button_b ? 1 : 0);
    v.push_back(c.thumbstick_press ? 1 : 0);
  }
  return v;
}

record::Frame FrameOf(const Session& session, const embody::OperatorInput& input) {
  const sim::WorldState& w = session.world();
  record::Frame f;
  f.tick = session.ticks();
  f.t = w.time();
  f.input = FlattenInput(input);
  f.base = Pose(w.X_WB());
  f.q.assign(w.robot_q().begin(), w.robot_q().end());
  for (int o = 0; o < session.sim_model().num_objects(); ++o) f.objects.push_back(Pose(w.ObjectPose(o)));
  w.FurnitureConfiguration(f.furniture_q);
  const embody::BodyOutput& body = session.body();
  for (size_t a = 0; a < body.arms.size(); ++a) {
    const embody::ArmOutput& arm = body.arms[a];
    record::ArmFrame af;
    af.attached = arm.attached;
    af.error = arm.position_error;
    af.target = Pose(arm.X_WC_target);
    af.gripper = w.GripOf(static_cast<int>(a)).closure;
    af.holding = a < static_cast<size_t>(session.sim_model().num_grippers()) ? w.held_object(static_cast<int>(a)) : -1;
    f.arms.push_back(af);
  }
  return f;
}

std::vector<record::EventRecord> EventsOf(const Session& session) {
  std::vector<record::EventRecord> out;
  const model::RobotModel& robot = session.mapping().robot();
  const sim::WorldModel& world = session.sim_model().world();
  for (const embody::Event& e : session.body_events()) {
    record::EventRecord r{e.time, std::string(embody::ToString(e.type)), "", "", e.value, session.ToJson(e)};
    if (e.arm >= 0) r.subject = session.mapping().profile().arms[e.arm].name;
    if (e.dof >= 0) r.subject = robot.dofs()[e.dof].name;
    r.t = session.world().time();  // one clock for the whole episode: the simulation's
    out.push_back(std::move(r));
  }
  for (const sim::Event& e : session.world().events()) {
    record::EventRecord r{e.time, std::string(sim::ToString(e.type)), "", "", e.value, session.ToJson(e)};
    if (e.object >= 0) r.subject = world.objects[e.object].name;
    if (e.robot_link >= 0) r.subject = robot.link(e.robot_link).name;
    if (e.gripper >= 0) r.other = session.sim_model().gripper(e.gripper).name;
    if (e.on_object >= 0) r.other = world.objects[e.on_object].name;
    else if (e.furniture_link >= 0 && r.other.empty()) r.other = world.furniture->link(e.furniture_link).name;
    if (e.gripper >= 0 && e.furniture_link >= 0 && e.object < 0) r.subject = world.furniture->link(e.furniture_link).name;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace deimos::session
