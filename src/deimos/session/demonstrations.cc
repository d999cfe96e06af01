#include "deimos/session/demonstrations.h"

#include <algorithm>
#include <cmath>

#include "deimos/common/random.h"
#include "deimos/record/recorder.h"
#include "deimos/sim/base_path.h"
#include "deimos/session/recording.h"
#include "deimos/session/tick.h"

namespace deimos::session {

namespace {


// An object's shape as a person sees it: its box in its own frame, and whether it is open at
// the top (a cup, a bowl: grasped by the rim) or flat (a spoon: grasped in the middle).
struct Shape {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  bool hollow = false, flat = false;
  double long_axis = 0;  // rad in the object frame: its longer horizontal side
  double radius() const { return 0.5 * std::max(hi.x() - lo.x(), hi.y() - lo.y()); }
};

Shape ShapeOf(const model::RobotModel& object) {
  Shape s;
  s.lo = Eigen::Vector3d::Constant(INFINITY);
  s.hi = Eigen::Vector3d::Constant(-INFINITY);
  const model::Link& link = object.link(0);
  auto half_of = [](const model::Collision& c) -> Eigen::Vector3d {
    const model::Geometry& g = c.geometry;
    if (g.type == model::GeometryType::kBox) return Eigen::Vector3d(0.5 * g.box_size);
    if (g.type == model::GeometryType::kCylinder) return Eigen::Vector3d(g.radius, g.radius, 0.5 * g.length);
    return Eigen::Vector3d::Constant(g.radius);
  };
  for (const model::Collision& c : link.collisions) {
    const Eigen::Vector3d half = c.X_LG.linear().cwiseAbs() * half_of(c);
    s.lo = s.lo.cwiseMin(c.X_LG.translation() - half);
    s.hi = s.hi.cwiseMax(c.X_LG.translation() + half);
  }
  if (link.collisions.empty()) s.lo = s.hi = Eigen::Vector3d::Zero();
  s.flat = s.hi.z() - s.lo.z() < 0.03;
  // Open at the top: the middle, just below the rim, is inside none of its parts.
  const Eigen::Vector3d probe(0.5 * (s.lo.x() + s.hi.x()), 0.5 * (s.lo.y() + s.hi.y()), s.hi.z() - 0.01);
  s.hollow = !s.flat && std::none_of(link.collisions.begin(), link.collisions.end(), [&](const model::Collision& c) {
    const Eigen::Vector3d p = c.X_LG.inverse() * probe;
    return (p.cwiseAbs() - half_of(c)).maxCoeff() <= 0;
  });
  s.long_axis = (s.hi.x() - s.lo.x()) >= (s.hi.y() - s.lo.y()) ? 0.0 : M_PI / 2;
  return s;
}

}  // namespace

sim::WorldModel Scatter(const sim::WorldModel& world, std::uint64_t seed, double jitter,
                        const std::vector<std::string>& objects) {
  sim::WorldModel w = world;
  if (!w.task || jitter <= 0) return w;
  SplitMix64 rng(seed * 0x9E3779B97F4A7C15ull + 11);
  const sim::Surface& from = w.task->from;
  std::vector<int> moved;
  for (const sim::Placement& p : w.task->places) {
    if (!objects.empty() && std::find(objects.begin(), objects.end(), p.object) == objects.end()) continue;
    const int i = w.FindObject(p.object);
    if (i < 0) continue;
    const Shape shape = ShapeOf(*w.objects[i].model);
    const RigidTransform X_FO0 = from.X_WF.inverse() * world.objects[i].X_WO_spawn;
    for (int attempt = 0; attempt < 50; ++attempt) {
      Eigen::Vector3d p_F = X_FO0.translation() + Eigen::Vector3d(rng.Uniform(-jitter, jitter), rng.Uniform(-jitter, jitter), 0);
      const double r = shape.radius();
      p_F.x() = std::clamp(p_F.x(), r + 0.02, from.depth - r - 0.02);
      p_F.y() = std::clamp(p_F.y(), -0.5 * from.width + r + 0.02, 0.5 * from.width - r - 0.02);
      const double yaw = p.upright ? rng.Uniform(-M_PI, M_PI) : rng.Uniform(-0.25, 0.25);
      RigidTransform X_WO = from.X_WF * RigidTransform(Eigen::Translation3d(p_F));
      X_WO.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * world.objects[i].X_WO_spawn.linear();
      X_WO.translation().z() = world.objects[i].X_WO_spawn.translation().z();
      bool apart = true;
      for (int j = 0; j < static_cast<int>(w.objects.size()); ++j) {
        if (j == i) continue;
        const bool settled = std::find(moved.begin(), moved.end(), j) != moved.end() || !w.task->PlaceOf(w.objects[j].name) ||
                             (!objects.empty() && std::find(objects.begin(), objects.end(), w.objects[j].name) == objects.end());
        if (!settled) continue;
        const double need = r + ShapeOf(*w.objects[j].model).radius() + 0.03;
        if ((w.objects[j].X_WO_spawn.translation() - X_WO.translation()).head<2>().norm() < need) apart = false;
      }
      if (apart || attempt == 49) {
        w.objects[i].X_WO_spawn = X_WO;
        break;
      }
    }
    moved.push_back(i);
  }
  return w;
}

namespace {

// One person doing one pick-and-place inside the robot, reacting to what its body shows.
class Demonstrator {
 public:
  Demonstrator(Session& session, record::Recorder* recorder, const PersonModel& model, const embody::VirtualPerson& person,
               int hand, bool hands_only, SplitMix64& rng)
      : s_(session), recorder_(recorder), model_(model), op_(person, session.rate()), hand_(hand), hands_only_(hands_only),
        rng_(rng), checker_(session.shared_sim_model()) {
    const embody::RobotProfile& profile = session.mapping().profile();
    for (size_t a = 0; a < profile.arms.size(); ++a) {
      if (profile.arms[a].hand == hand) arm_ = static_cast<int>(a);
    }
    X_SW_ = session.mapping().options().X_WS.inverse();
    body_links_ = session.mapping().BodyLinks();
    // The body as the person stands at the start (before the first tick it is the URDF's zero
    // posture, the PR2's arms straight out).
    op_.Wait(1.0 / session.rate());
    Play();
  }

  int arm() const { return arm_; }
  bool attached() const { return arm_ < 0 || s_.body().arms[arm_].attached; }
  double drawn_back() const { return drawn_back_; }
  // What the hand holds reaches `hang` (m) below it.
  void Carry(double hang) { hang_ = hang; }
  int corrections() const { return corrections_; }
  int walks_round() const { return walks_round_; }

  // Runs the queued activities; true when the arm was attached at the end.
  bool Play() {
    ScriptCommander commander(op_);
    Run(s_, commander, recorder_);
    return arm_ < 0 || s_.body().arms[arm_].attached;
  }
  bool BaseBumps() {
    std::vector<sim::RobotContact> contacts;
    s_.world().RobotFurnitureContacts(contacts);
    return std::any_of(contacts.begin(), contacts.end(), [&](const sim::RobotContact& c) { return BodyLink(c.robot_link); });
  }
  bool BodyLink(int l) const { return l >= 0 && l < static_cast<int>(body_links_.size()) && body_links_[l]; }
  // Where the body bumps only into something beside it (a stool by the shelf, not the surface
  // it works on) with a link off to one side (a shoulder): which way along the surface's edge
  // (+1 or -1, its y) is away from it; 0 otherwise.
  int AwayFromBesideBump() const {
    if (!surface_) return 0;
    std::vector<sim::RobotContact> contacts;
    s_.world().RobotFurnitureContacts(contacts);
    const sim::WorldModel& w = s_.sim_model().world();
    const RigidTransform X_BW = s_.world().X_WB().inverse();
    double side = 0;
    for (const sim::RobotContact& c : contacts) {
      if (!BodyLink(c.robot_link)) continue;
      if (c.furniture_link < 0 || w.furniture->link(c.furniture_link).name == surface_->link) return 0;
      const double y = (X_BW * s_.world().RobotLinkPose(c.robot_link).translation()).y();
      if (std::abs(y) < 0.1 || (side != 0 && (y > 0) != (side > 0))) return 0;  // in the middle, or on both sides
      side = y;
    }
    if (side == 0) return 0;
    // The robot's left in the surface's frame.
    const Eigen::Vector3d left_F = surface_->X_WF.linear().transpose() * s_.world().X_WB().linear().col(1);
    if (std::abs(left_F.y()) < 0.5) return 0;
    return (side > 0) == (left_F.y() > 0) ? -1 : 1;
  }

  // Walks so that the eyes stand `back` behind the edge of `surface` at `along` (surface y),
  // facing into it. Inside the robot the person comes in the last half metre in small steps
  // and stops, one step back, when the robot's base bumps into the furniture (they see it).
  // The body faces `work` (world), what the hands will work on: a person stands turned to the
  // bowl they are about to take, not square to the counter and then turned to it by looking
  // (the turn would swing the robot's base into what it stands beside).
  void Stand(const sim::Surface& surface, double back, double along, const Eigen::Vector3d& work) {
    surface_ = &surface;
    square_ = false;
    work_ = work;
    along_ = along;
    if (hands_only_) {
      back_ = back;
      Go();
      op_.Wait(0.3);
      Play();
      return;
    }
    // Where a stool, a bin or a wall stands in the spot, beside it: the nearest place along the
    // edge with room for the whole robot as it is (its walk there can be planned), else the
    // nearest with room for its body (the arms find their way: carrying a cup near a wall, they
    // touch something everywhere).
    auto nearest_room = [&](bool whole) {
      for (double shift = 0; std::abs(shift) <= model_.sidestep_max + 1e-9;
           shift = shift > 0 ? -shift : -shift + model_.sidestep) {
        along_ = along + shift;
        if (RoomAt(back, whole)) return true;
      }
      return false;
    };
    if (!nearest_room(true) && !nearest_room(false)) along_ = along;
    // From half a metre further back, or less where the room has no more (a wall behind), but
    // not so near that the robot's base would stand in the furniture.
    const double clear = BackWithFrontShort(model_.walk_clearance + 0.02);
    back_ = std::max(back + model_.approach_from, clear);
    while (back_ > std::max(back + 0.1, clear) + 1e-9 && !FreeToStand()) back_ = std::max(back_ - 0.1, clear);
    WalkRound();
    // Coming in, the hands that hold nothing are held up over the surface's height (a short
    // person's hands at rest are below a high counter, and the robot's arms would go into it).
    const double top = surface.X_WF.translation().z() + model_.hands_over;
    // The hand that carries something holds it as high over the surface (its foot, `hang_`
    // below the hand): a bowl carried from a table to a higher counter would hit its edge.
    for (int h = 0; h < 2; ++h) {
      const bool carrying = h == hand_ && arm_ >= 0 && s_.world().held_object(arm_) >= 0;
      if (!carrying) {
        op_.HoldUp(h, model_.hands_in, top, 0.5);
      } else if (!hands_only_) {
        op_.HoldUp(h, model_.carry_in, top + hang_, 0.5);
      }
    }
    while (back_ > back + 1e-9) {
      // A person sees the counter come near and does not walk the robot into it: the step
      // that would make the robot touch something is not taken (half of it, if that is free).
      const double next = std::max(back, back_ - model_.step_back);
      if (!BaseFreeAt(next)) {
        if (BaseFreeAt(0.5 * (back_ + next))) back_ = 0.5 * (back_ + next);
        Go();
        op_.Wait(0.1);
        Play();
        break;
      }
      back_ = next;
      Go();
      op_.Wait(0.1);
      Play();
      if (BaseBumps()) {
        back_ += model_.bump_back;
        ++corrections_;
        Go();
        op_.Wait(0.3);
        Play();
        break;
      }
    }
  }
  // A step towards the surface (`by` < 0) or away from it.
  void Step(double by) {
    if (by < 0 && !BaseFreeAt(back_ + by)) {  // no room closer: the arm will have to do
      if (!BaseFreeAt(back_ + 0.5 * by)) return;
      by *= 0.5;
    }
    back_ += by;
    ++corrections_;
    Go();
    op_.Wait(0.2);
    Play();
    if (by < 0 && BaseBumps()) {  // too close: back to where it was, and the arm will have to do
      back_ -= by;
      Go();
      Play();
    }
  }
  double yaw_W() const {
    if (square_) return YawOf(surface_->X_WF);
    const Eigen::Vector2d to = work_.head<2>() - eyes_W().head<2>();
    return to.norm() > 0.05 ? std::atan2(to.y(), to.x()) : YawOf(surface_->X_WF);
  }
  Eigen::Vector3d eyes_W() const {
    return (surface_->X_WF * Eigen::Vector3d(-back_, along_, 0));
  }
  // The horizontal unit direction from p_W (world) to the person's eyes; zero right under them.
  Eigen::Vector3d TowardsBody(const Eigen::Vector3d& p_W) const {
    Eigen::Vector3d d = eyes_W() - p_W;
    d.z() = 0;
    return d.norm() < 1e-6 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(d.normalized());
  }

  // Reaches the hand to X_WC (world) in `seconds`; inside the robot, steps closer and tries
  // again while the gripper stays detached.
  bool Reach(const RigidTransform& X_WC, double seconds) {
    op_.Reach(hand_, X_SW_ * X_WC, seconds);
    bool attached = Play();
    // Turning to the object swings the robot's body too: bumped, the person backs off. Bumped
    // beside (a shoulder against the stool by the shelf), they step along the edge away from it
    // instead: backing off leaves the stool where it was and the object out of reach.
    for (int i = 0; i < 3 && !hands_only_ && BaseBumps(); ++i) {
      const int away = model_.step_away_beside ? AwayFromBesideBump() : 0;
      const double along = along_;
      along_ += away * model_.sidestep;
      if (away == 0 || !BaseFreeAt(back_)) {
        along_ = along;
        back_ += model_.bump_back;
      }
      ++corrections_;
      Go();
      op_.Reach(hand_, X_SW_ * X_WC, 0.5);
      attached = Play();
    }
    // Detached: a step closer; when the gripper then ends up further from the hand (a hand too
    // near the body for the arm), steps back instead.
    double gap = arm_ >= 0 ? s_.body().arms[arm_].position_error : 0;
    double step = -model_.step_closer;
    for (int i = 0; i < model_.max_retries && !hands_only_ && !attached; ++i) {
      Step(step);
      op_.Reach(hand_, X_SW_ * X_WC, 0.6);
      op_.Wait(0.2);
      attached = Play();
      const double now = s_.body().arms[arm_].position_error;
      if (now > gap + 0.005) step = -step;
      gap = now;
    }
    if (!attached && !hands_only_ && !on_toes_ && model_.tiptoe > 0) {
      on_toes_ = true;
      ++corrections_;
      op_.Crouch(op_.eye_height() + model_.tiptoe, 0.4);
      Play();
      WaitForTorso();
      op_.Reach(hand_, X_SW_ * X_WC, 0.6);
      op_.Wait(0.2);
      attached = Play();
    }
    if (!attached && !hands_only_ && !square_ && model_.square_up) attached = SquareUp(X_WC);
    return attached;
  }
  // Still detached with no room closer: a person turned to what they work on (the robot's base
  // turned with them, its front corner at the edge) turns square to the surface, comes in as
  // far as the base lets them and reaches again. They stay square until they walk on.
  bool SquareUp(const RigidTransform& X_WC) {
    square_ = true;
    if (!BaseFreeAt(back_)) {
      square_ = false;
      return false;
    }
    ++corrections_;
    const double nearest = BackWithFrontShort(0.0);
    while (back_ - model_.step_closer >= nearest && BaseFreeAt(back_ - model_.step_closer)) back_ -= model_.step_closer;
    Go();
    op_.Wait(0.3);
    Play();
    if (BaseBumps()) {
      back_ += model_.bump_back;
      Go();
      Play();
    }
    op_.Reach(hand_, X_SW_ * X_WC, 0.6);
    op_.Wait(0.2);
    return Play();
  }
  // Brings object `obj` (held) over its place at p_W (world) by X_above and down to X_put, as a
  // person watching it does inside the robot: lined up over its place (it may have slid or turned
  // in the fingers since the grasp), then lowered until it sits at the height rest_z (a cup let
  // go above the counter can hang on the opening fingers). X_put: where the hand ends.
  void PutDown(int obj, const Eigen::Vector3d& p_W, double rest_z, RigidTransform X_above, RigidTransform& X_put) {
    auto holding = [&] { return !hands_only_ && arm_ >= 0 && s_.world().held_object(arm_) == obj; };
    // Detached over the place, the person lowers the object to it all the same and sees whether
    // the gripper comes back onto the hand there (a short person's robot reaches further out
    // lower down, under a high shelf); only where it does not do they draw back.
    bool down = false, short_of = false;
    if (!Reach(X_above, 1.2) && holding()) {
      down = Adjust(X_above, X_put, 0.6);
      if (!down) short_of = DrawBack(X_above, X_put);
    }
    for (int i = 0; i < 2 && holding() && !short_of && !down; ++i) {
      Eigen::Vector3d off = p_W - s_.world().ObjectPose(obj).translation();
      off.z() = 0;
      if (off.norm() <= model_.line_up) break;
      RigidTransform X_over = X_above;
      X_over.translation() += off;
      if (!Adjust(X_above, X_over, 0.5)) break;
      X_above = X_over;
      X_put.translation() += off;
    }
    if (!down && !Reach(X_put, 0.9) && holding()) DrawBack(X_put, X_above);
    for (double lowered = 0; holding();) {
      const double gap = s_.world().ObjectPose(obj).translation().z() - rest_z;
      const double by = std::min(gap - 0.5 * model_.set_down_gap, model_.set_down_max - lowered);
      if (gap <= model_.set_down_gap || by < 0.001) break;
      RigidTransform X_lower = X_put;
      X_lower.translation().z() -= by;
      if (!Adjust(X_put, X_lower, 0.4)) break;
      X_put = X_lower;
      lowered += by;
    }
  }
  // Still detached where the hand is to go (X_at: out of the arm's reach from anywhere the
  // robot could stand), the person draws the hand back towards the body until the gripper is on
  // it again, and goes on from there: the object is put down nearer than its place, but where
  // the robot holds it. X_also moves with it. True when the gripper came back.
  bool DrawBack(RigidTransform& X_at, RigidTransform& X_also) {
    if (hands_only_ || arm_ < 0 || !(model_.draw_back > 0) || !surface_) return false;
    const Eigen::Vector3d towards = TowardsBody(X_at.translation());
    if (towards.isZero()) return false;
    // Not so far that the object would come back over the edge: its middle stays
    // `draw_back_inside` in from it.
    double most = model_.draw_back_max;
    const int held = s_.world().held_object(arm_);
    const Eigen::Matrix3d R_FW = surface_->X_WF.linear().transpose();
    const double out = -(R_FW * towards).x();  // how much of each metre drawn back is towards the edge
    if (held >= 0 && out > 1e-6) {
      const double in = (surface_->X_WF.inverse() * s_.world().ObjectPose(held).translation()).x();
      most = std::min(most, (in - model_.draw_back_inside) / out);
    }
    ++corrections_;
    for (double by = model_.draw_back; by <= most + 1e-9; by += model_.draw_back) {
      RigidTransform X = X_at;
      X.translation() += by * towards;
      op_.Reach(hand_, X_SW_ * X, 0.4);
      if (Play()) {
        X_at = X;
        X_also.translation() += by * towards;
        drawn_back_ += by;
        return true;
      }
    }
    op_.Reach(hand_, X_SW_ * X_at, 0.6);
    Play();
    return false;
  }
  // After letting go, the hand away from X_put to X_away as it came (up from a rim), then back
  // towards the body at that height before it comes down to rest: straight down to rest from
  // over the object, the gripper would pass through what it just put down. Inside the robot,
  // where X_away is beyond the arm's reach, the hand goes only as far as the gripper follows it
  // (a gripper left behind comes back onto the hand through the object, and knocks it off).
  void Leave(const RigidTransform& X_put, const RigidTransform& X_away) {
    if (hands_only_ || arm_ < 0) {
      Reach(X_away, 0.7);
      return;
    }
    RigidTransform X_back = X_away;
    if (!Adjust(X_put, X_away, 0.7)) {
      X_back.translation() = 0.5 * (X_put.translation() + X_away.translation());
      if (!Adjust(X_put, X_back, 0.4)) X_back = X_put;
    }
    X_back.translation() += model_.leave_back * TowardsBody(X_back.translation());
    op_.Reach(hand_, X_SW_ * X_back, 0.6);
    Play();
  }
  // A small move of the hand, watching the object (lining it up, lowering it): no steps; one
  // that detaches the gripper is taken back. True when it held.
  bool Adjust(const RigidTransform& X_from, const RigidTransform& X_to, double seconds) {
    op_.Reach(hand_, X_SW_ * X_to, seconds);
    if (Play()) return true;
    op_.Reach(hand_, X_SW_ * X_from, seconds);
    Play();
    return false;
  }
  // Squeezes (or lets go of) the trigger, then waits as a person watching the gripper does:
  // until its fingers have got where the trigger sends them, at their URDF speed (the PR2's
  // take 1.1 s from open to closed), and a moment more.
  void Squeeze(double trigger) {
    op_.Squeeze(hand_, trigger, 0.5);
    Play();
    for (int i = 0; i < 20 && !GripperThere(trigger); ++i) {
      op_.Wait(0.1);
      Play();
    }
    op_.Wait(0.2);
    Play();
  }
  bool GripperThere(double trigger) const {
    if (hands_only_ || arm_ < 0) return true;
    const embody::GripperProfile& g = s_.mapping().profile().arms[arm_].gripper;
    for (size_t k = 0; k < g.dofs.size(); ++k) {
      if (std::abs(s_.body().q[g.dofs[k]] - g.At(k, trigger)) > 1e-3) return false;
    }
    return true;
  }
  void Rest() {
    op_.Rest(hand_);
    OffToes();
    op_.Wait(1.0);
    Play();
  }
  // The hand holding the object drawn in towards the body for the walk (its height kept), and
  // the person down from tiptoe.
  void DrawIn(double x_max) {
    if (hands_only_) return;
    op_.DrawIn(hand_, x_max);
    OffToes();
    Play();
  }
  void Look(const Eigen::Vector3d& p_W) {
    op_.LookAt(X_SW_ * p_W, 0.4);
    Play();
  }

 private:
  void Go() { WalkEyes(eyes_W().head<2>(), yaw_W()); }
  // Waits while the robot's torso still moves (the PR2's rises 13 mm/s: a person on tiptoe
  // sees it come up), at most `torso_wait` s.
  void WaitForTorso() {
    const int t = s_.mapping().profile().torso_dof;
    if (t < 0) return;
    for (double waited = 0; waited < model_.torso_wait; waited += 0.2) {
      const double before = s_.body().q[t];
      op_.Wait(0.2);
      Play();
      if (std::abs(s_.body().q[t] - before) < 1e-4) break;
    }
  }
  void OffToes() {
    if (on_toes_) op_.Crouch(op_.eye_height() - model_.tiptoe, 0.4);
    on_toes_ = false;
  }
  void WalkEyes(const Eigen::Vector2d& p_W, double yaw_W) {
    const Eigen::Vector3d p_S = X_SW_ * Eigen::Vector3d(p_W.x(), p_W.y(), 0);
    op_.WalkTo(p_S.x(), p_S.y(), yaw_W + YawOf(X_SW_));
  }
  // The robot's base where Go() would put it.
  RigidTransform BaseThere() const {
    const double yaw = yaw_W();
    const Eigen::Vector2d p = eyes_W().head<2>() - Eigen::Rotation2Dd(yaw) * s_.mapping().head_axis_B();
    return YawFrame(Eigen::Vector3d(p.x(), p.y(), s_.body().X_WB.translation().z()), yaw);
  }
  sim::Obstacles Carried() const {
    sim::Obstacles o;
    o.margin = 0;
    if (arm_ >= 0 && s_.world().held_object(arm_) >= 0) {
      o.held = {arm_, s_.world().held_object(arm_), s_.world().HeldPose(arm_)};
    }
    return o;
  }
  // How far behind the edge the eyes stand when the robot's base, facing the surface, has its
  // front `gap` short of the edge.
  double BackWithFrontShort(double gap) const {
    return s_.mapping().profile().BaseFront() - s_.mapping().head_axis_B().x() + gap;
  }
  // Whether the robot, as it is now, would stand there with `margin` (m) from everything.
  bool FreeToStand(double margin) {
    checker_.Update(s_.world());
    const sim::Obstacles o = Carried();
    return !checker_.Check(BaseThere(), s_.body().q, o.held, o.ignore, margin).colliding;
  }
  bool FreeToStand() { return FreeToStand(model_.walk_clearance); }
  // Whether the robot, as it is now, would stand `back` behind the edge touching nothing
  // nearer than `margin`.
  bool FreeAt(double back, double margin) {
    const double keep = back_;
    back_ = back;
    const bool free = FreeToStand(margin);
    back_ = keep;
    return free;
  }
  // Whether the robot's body (its base, torso, head and shoulders: a torso over the base's
  // front stops it under a table's top) would stand `back` behind the edge touching nothing
  // but what it holds (its arms find their way again from there).
  bool BaseFreeAt(double back) {
    const double keep = back_;
    back_ = back;
    checker_.Update(s_.world());
    const int held = arm_ >= 0 ? s_.world().held_object(arm_) : -1;
    const bool free = !checker_.CheckLinks(BaseThere(), s_.body().q, body_links_, 0.0, {&held, held >= 0 ? 1u : 0u}).colliding;
    back_ = keep;
    return free;
  }
  // Whether the whole robot as it is (`whole`) or its body (BaseFreeAt), come in to `back` at
  // along_ (or to `room_gap` short of the edge, clear of a drawer's handle, where its front
  // would be further in), touches nothing.
  bool RoomAt(double back, bool whole) {
    const double at = std::max(back, BackWithFrontShort(model_.room_gap));
    return whole ? FreeAt(at, 0.0) : BaseFreeAt(at);
  }
  // Walks to where Go() sends the person, round the furniture in the way: a person inside the
  // robot sees the table between them and where they go, and walks round it. When the straight
  // walk would take the robot's base (the arms as they are, with what the hand holds) through
  // something, the walk follows a path the base can take (sim::PlanBase, `walk_clearance`
  // from everything), the head straight ahead so that the body keeps its heading; with no such
  // path, straight as before (and the bumps show).
  void WalkRound() {
    const Eigen::Vector2d axis = s_.mapping().head_axis_B();
    const RigidTransform X_WB = s_.body().X_WB;
    const RigidTransform goal = BaseThere();
    checker_.Update(s_.world());
    sim::Obstacles o = Carried();
    const std::vector<double>& q = s_.body().q;
    if (model_.walk_round && !sim::BaseMotionFree(checker_, X_WB, goal, q, o)) {
      sim::BasePlanOptions po;
      po.backoff_max = model_.walk_backoff;
      o.margin = model_.walk_clearance;
      auto plan = sim::PlanBase(checker_, X_WB, goal, q, o, po);
      if (!plan.ok()) {  // too close to something already: touching is better than through
        o.margin = 0;
        plan = sim::PlanBase(checker_, X_WB, goal, q, o, po);
      }
      if (plan.ok()) {
        op_.LookAhead(0.3);
        for (size_t i = 1; i + 1 < plan->path.size(); ++i) {
          const RigidTransform& X = plan->path[i];
          WalkEyes(X.translation().head<2>() + Eigen::Rotation2Dd(YawOf(X)) * axis, YawOf(X));
          op_.Wait(model_.walk_pause);
        }
        ++walks_round_;
      }
    }
    Go();
    Play();
  }

  Session& s_;
  record::Recorder* recorder_;
  const PersonModel& model_;
  embody::ScriptedOperator op_;
  int hand_, arm_ = -1;
  bool hands_only_;
  SplitMix64& rng_;
  RigidTransform X_SW_ = RigidTransform::Identity();
  const sim::Surface* surface_ = nullptr;
  Eigen::Vector3d work_ = Eigen::Vector3d::Zero();
  double back_ = 0.25, along_ = 0, hang_ = 0, drawn_back_ = 0;
  bool on_toes_ = false, square_ = false;
  int corrections_ = 0, walks_round_ = 0;
  sim::CollisionChecker checker_;
  std::vector<std::uint8_t> body_links_;  // per robot link: the body (BodyMapping::BodyLinks)
};

// How the person takes an object of `shape` at X_WO, standing with their eyes at `eyes` and
// using `hand` (a hand of three fingers or more when `hand_grip`, else a gripper).
struct Grasp {
  Eigen::Matrix3d R_down = Eigen::Matrix3d::Identity();  // the hand's turn at the grasp
  Eigen::Vector3d p_grasp = Eigen::Vector3d::Zero();     // where the hand goes (world)
  Eigen::Vector3d away = Eigen::Vector3d::UnitZ();       // the pre-grasp's direction from it
  double pre = 0;                                        // and distance
  bool hand_grip = false;
};

Grasp GraspOf(const Shape& shape, const RigidTransform& X_WO, const Eigen::Vector3d& eyes, int hand, bool hand_grip,
              const PersonModel& pm, SplitMix64& rng) {
  Grasp g;
  // The grasp: the near rim of an open object, the middle of a flat one, the top of others;
  // the hand pointing down, turned a little, the fingers across a flat object's long side.
  Eigen::Vector3d towards = X_WO.translation() - eyes;
  towards.z() = 0;
  towards.normalize();
  double grip_yaw = std::atan2(towards.y(), towards.x()) + rng.Uniform(-pm.grip_yaw, pm.grip_yaw);
  Eigen::Vector3d p_grasp = X_WO.translation();
  if (shape.hollow) {
    const double rim = 0.5 * std::min(shape.hi.x() - shape.lo.x(), shape.hi.y() - shape.lo.y()) - 0.004;
    grip_yaw = std::atan2(towards.y(), towards.x());  // the fingers across the rim
    p_grasp += -rim * towards + Eigen::Vector3d(0, 0, shape.hi.z() - 0.015);
  } else if (shape.flat) {
    const double along = YawOf(X_WO) + shape.long_axis;
    // Fingers close along the hand's x: across the long side, the turn nearest the person's.
    double across = along + M_PI / 2;
    const double facing = std::atan2(towards.y(), towards.x());
    across = facing + std::remainder(across - facing, M_PI);
    grip_yaw = across;
    p_grasp.z() += shape.hi.z() + 0.004;
  } else {
    p_grasp.z() += shape.hi.z() - 0.02;
  }
  Eigen::Matrix3d R_down = RotationFromRpy(M_PI / 2, M_PI / 2, grip_yaw);
  const double tilt = rng.Uniform(-pm.approach_tilt, pm.approach_tilt), tilt_dir = rng.Uniform(-M_PI, M_PI);
  const double pre = rng.Uniform(pm.pregrasp_min, pm.pregrasp_max);
  Eigen::Vector3d away(std::sin(tilt) * std::cos(tilt_dir), std::sin(tilt) * std::sin(tilt_dir), std::cos(tilt));
  g.hand_grip = hand_grip;
  if (hand_grip) {
    // A hand (three fingers or more; TIAGo's Hey5 has five) is used as a person uses their
    // own, whose frame the controller's is: x along the fingers, the palm's normal +y for
    // the right hand and -y for the left, the thumb up.
    const double palm = hand == 1 ? 1.0 : -1.0;
    const double facing = std::atan2(towards.y(), towards.x()) + rng.Uniform(-pm.grip_yaw, pm.grip_yaw);
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(facing, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const double base_z = X_WO.translation().z() + shape.lo.z(), top_z = X_WO.translation().z() + shape.hi.z();
    if (shape.flat) {
      // Flat (a spoon): the palm down on its middle, the fingers across it.
      R_down = Eigen::AngleAxisd(grip_yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
               RotationFromRpy(-palm * M_PI / 2, 0, 0);
      p_grasp = X_WO.translation();
      p_grasp.z() = top_z + 0.002;
      away = Eigen::Vector3d::UnitZ();
    } else if (shape.hollow && shape.radius() > pm.hand_wrap_max_radius) {
      // Too wide to hold round (a bowl): the palm down on the near rim, the fingers over it
      // and into the bowl, hooking its wall.
      R_down = Rz * RotationFromRpy(-palm * M_PI / 2, 0, 0);
      const double wall = shape.radius() - 0.004;
      p_grasp = X_WO.translation() - wall * (Rz * Eigen::Vector3d::UnitX());
      p_grasp.z() = top_z - 0.002;
      away = Eigen::Vector3d::UnitZ();
    } else {
      // The palm against its side, the fingers round it, the hand level, pointing away
      // from the person and high enough for the little finger to clear the counter.
      R_down = Rz;
      const double r = 0.5 * std::min(shape.hi.x() - shape.lo.x(), shape.hi.y() - shape.lo.y());
      // The object's middle over the palm, 4.5 cm short of the fingers' base (the hand's
      // frame), its side 5 mm into the palm: the fingers close round its far side.
      p_grasp = X_WO.translation() - Rz * Eigen::Vector3d(-0.045, palm * (r - 0.005), 0);
      p_grasp.z() = std::min(base_z + pm.hand_wrap_height, top_z - 0.01);
      away = (Rz * Eigen::Vector3d(0, -palm, 0) + Eigen::Vector3d(0, 0, 0.3)).normalized();
    }
  }
  g.R_down = R_down;
  g.p_grasp = p_grasp;
  g.away = away;
  g.pre = pre;
  return g;
}

}  // namespace

Result<std::vector<DemoEpisode>> GenerateDemos(std::shared_ptr<const model::RobotModel> robot,
                                               const embody::RobotProfile& profile, const sim::WorldModel& world,
                                               const std::string& where, const DemoOptions& options,
                                               const std::function<void(int, int)>& progress) {
  if (!world.task) return InvalidInput("world '" + world.name + "' has no task (docs/worlds.md)");
  const sim::Task& task = *world.task;
  std::vector<std::string> objects = options.objects;
  if (objects.empty()) {
    for (const sim::Placement& p : task.places) objects.push_back(p.object);
  }
  for (const std::string& o : objects) {
    if (!task.PlaceOf(o) || world.FindObject(o) < 0) return InvalidInput("the world's task has no object '" + o + "'");
  }
  const std::string label = !options.task.empty() ? options.task : task.name + (options.hands_only ? "-hands-only" : "");
  const PersonModel& pm = options.person;
  std::vector<DemoEpisode> out;
  const int total = static_cast<int>(objects.size()) * options.per_object;
  for (size_t oi = 0; oi < objects.size(); ++oi) {
    for (int n = 0; n < options.per_object; ++n) {
      const std::string& name = objects[oi];
      SplitMix64 rng(SplitMix64(options.seed * 1000003ull + oi * 7919ull + static_cast<std::uint64_t>(n) * 104729ull).Next());
      const sim::WorldModel w = Scatter(world, rng.Next(), options.spawn_jitter, {name});
      SessionOptions so;
      auto session = Session::Create(robot, profile, w, so);
      if (!session.ok()) return session.error();
      Session& s = **session;
      record::EpisodeInfo info = EpisodeInfoOf(s, label, "deimos demos generate");
      std::string warnings;
      record::RecorderOptions ro;
      ro.warn = [&](const std::string& m) { warnings += m + "\n"; };
      auto recorder = record::Recorder::Open(where, info, ro);

      embody::VirtualPerson person;
      person.height = rng.Uniform(pm.height_min, pm.height_max);
      person.seed = rng.Next();
      const int hand = rng.Uniform(0, 1) < pm.right_handed ? 1 : 0;
      Demonstrator d(s, recorder.get(), pm, person, hand, options.hands_only, rng);
      DemoEpisode ep;
      ep.object = name;
      ep.height = person.height;
      ep.hand = hand == 1 ? "right" : "left";
      const int obj = w.FindObject(name);
      const Shape shape = ShapeOf(*w.objects[obj].model);
      const sim::Placement& place = *task.PlaceOf(name);
      const RigidTransform X_WO = w.objects[obj].X_WO_spawn;
      // Stand in front of the object, the object on the side of the hand in use.
      const double side = hand == 1 ? 1.0 : -1.0;  // the object to the person's right: stand at larger y
      const Eigen::Vector3d p_FO = task.from.X_WF.inverse() * X_WO.translation();
      d.Stand(task.from, rng.Uniform(pm.eyes_to_edge_min, pm.eyes_to_edge_max),
              p_FO.y() + side * rng.Uniform(pm.lateral_min, pm.lateral_max), X_WO.translation());
      d.Look(X_WO.translation());
      const bool hand_grip = d.arm() >= 0 && s.sim_model().num_fingers(d.arm()) >= 3;
      const Grasp grasp = GraspOf(shape, X_WO, d.eyes_W(), hand, hand_grip, pm, rng);
      const Eigen::Matrix3d R_down = grasp.R_down;
      const Eigen::Vector3d p_grasp = grasp.p_grasp, away = grasp.away;
      const double pre = grasp.pre;
      RigidTransform X_grasp = RigidTransform::Identity();
      X_grasp.linear() = R_down;
      X_grasp.translation() = p_grasp;
      RigidTransform X_pre = X_grasp;
      X_pre.translation() += pre * away;
      d.Reach(X_pre, 1.2);
      d.Reach(X_grasp, 1.0);
      d.Squeeze(1.0);
      for (int retry = 0; retry < pm.grasp_retries && d.arm() >= 0 && s.world().held_object(d.arm()) != obj &&
                          !options.hands_only;
           ++retry) {
        // Missed: open, up, and again where the object is now (a knock moved it), the first
        // time a little lower.
        ++ep.corrections;
        d.Squeeze(0.0);
        d.Reach(X_pre, 0.6);
        const Eigen::Vector3d p_now = s.world().ObjectPose(obj).translation();
        Eigen::Vector3d moved = p_now - X_WO.translation() - (X_grasp.translation() - p_grasp);
        moved.z() = 0;
        if (moved.norm() < 0.005) moved.setZero();
        X_grasp.translation() += moved;
        X_pre.translation() += moved;
        if (retry == 0) X_grasp.translation().z() -= 0.01;
        if (moved.norm() > 0) d.Reach(X_pre, 0.6);
        d.Reach(X_grasp, 0.8);
        d.Squeeze(1.0);
      }
      const double lift = rng.Uniform(pm.lift_min, pm.lift_max);
      RigidTransform X_lift = X_grasp;
      X_lift.translation().z() += lift;
      d.Reach(X_lift, 0.9);
      d.Carry(p_grasp.z() - (X_WO.translation().z() + shape.lo.z()));
      d.DrawIn(pm.carry_in);
      // Carry to the target surface and put it at its place, held as it was grasped.
      const RigidTransform X_WT = task.X_WO(place);
      const Eigen::Vector3d p_FT = place.X_FO.translation();
      d.Stand(task.to, rng.Uniform(pm.eyes_to_edge_min, pm.eyes_to_edge_max),
              p_FT.y() + side * rng.Uniform(pm.lateral_min, pm.lateral_max), X_WT.translation());
      const double turn = YawOf(task.to.X_WF) - YawOf(task.from.X_WF);
      const Eigen::Matrix3d Rz = Eigen::AngleAxisd(turn, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      const Eigen::Vector3d offset = Rz * (p_grasp - X_WO.translation());
      // Where it stands on the target (its height above the source, above the target) and the hand
      // 1 cm over where it would hold it there.
      const double rest_z = task.to.X_WF.translation().z() + (X_WO.translation().z() - task.from.X_WF.translation().z());
      Eigen::Vector3d p_put = X_WT.translation() + offset;
      p_put.z() = rest_z + (p_grasp.z() - X_WO.translation().z()) + 0.01;
      RigidTransform X_put = RigidTransform::Identity();
      X_put.linear() = Rz * R_down;
      X_put.translation() = p_put;
      RigidTransform X_above = X_put;
      X_above.translation().z() += 0.08;
      d.Look(X_WT.translation());
      d.PutDown(obj, X_WT.translation(), rest_z, X_above, X_put);
      ep.released_detached = !options.hands_only && d.arm() >= 0 && s.world().held_object(d.arm()) == obj && !d.attached();
      ep.drawn_back = d.drawn_back();
      d.Squeeze(0.0);
      RigidTransform X_up = X_put;
      // Away as it came: up from a rim or a flat object, sideways off a hand's side grasp.
      X_up.translation() += 0.12 * (hand_grip ? Eigen::Vector3d(Rz * away) : Eigen::Vector3d::UnitZ());
      d.Leave(X_put, X_up);
      d.Rest();
      ep.corrections += d.corrections();
      ep.walks_round = d.walks_round();
      const auto [link, on_object] = s.world().support(obj);
      ep.placed = link >= 0 && w.furniture->link(link).name == task.to.link;
      (void)on_object;
      Status finished = recorder->Finish(s.world().time());
      if (!finished.ok()) return finished.error();
      ep.id = recorder->episode();
      out.push_back(ep);
      if (progress) progress(static_cast<int>(out.size()), total);
    }
  }
  return out;
}

}  // namespace deimos::session
