#include "deimos/embody/scripted_operator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
#include <memory>
#include <numbers>

namespace deimos::embody {

namespace {

// Minimum-jerk profile: 0 -> 1 with zero velocity and acceleration at both ends.
double MinJerk(double s) { return s * s * s * (10 - 15 * s + 6 * s * s); }

RigidTransform Body(double x, double y, double yaw) {
  RigidTransform X = RigidTransform::Identity();
  X.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(x, y, 0);
  return X;
}

RigidTransform Interpolate(const RigidTransform& a, const RigidTransform& b, double s) {
  RigidTransform X = RigidTransform::Identity();
  X.translation() = a.translation() + s * (b.translation() - a.translation());
  X.linear() = Eigen::Quaterniond(a.linear()).slerp(s, Eigen::Quaterniond(b.linear())).toRotationMatrix();
  return X;
}

}  // namespace

ScriptedOperator::ScriptedOperator(VirtualPerson person, double rate)
    : person_(person), dt_(1.0 / rate), eye_height_(0.936 * person.height), rng_(person.seed) {
  X_BG_[0] = RestHand(person_, 0);
  X_BG_[1] = RestHand(person_, 1);
}

RigidTransform ScriptedOperator::RestHand(const VirtualPerson& p, int hand) {
  // Forearms forward, hands in front of the hips, pointing forward.
  RigidTransform X = RigidTransform::Identity();
  X.translation() = Eigen::Vector3d(0.35, hand == 0 ? 0.2 : -0.2, 0.936 * p.height - 0.65);
  return X;
}

void ScriptedOperator::Push(double duration, std::function<void(double)> start, std::function<void(double)> update) {
  queue_.push_back({std::max(duration, dt_), std::move(start), std::move(update), next_phase_});
}

double ScriptedOperator::Noise() {
  // Box-Muller from the seeded generator.
  const double u1 = std::max(1e-12, rng_.Uniform(0, 1)), u2 = rng_.Uniform(0, 1);
  return person_.hand_noise * std::sqrt(-2 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
}

ScriptedOperator& ScriptedOperator::WalkTo(double x, double y, double yaw, double seconds) {
  // The duration follows from the distance and the turn, known only when the walk starts, so
  // the activity sizes itself then (unless it is given: a slow push of a drawer).
  auto from = std::make_shared<std::array<double, 3>>();
  auto duration = std::make_shared<double>(0);
  Activity a;
  a.duration = dt_;
  a.phase = next_phase_;
  a.start = [this, from, x, y, yaw, duration, seconds](double) {
    *from = {x_, y_, yaw_};
    const double d = std::hypot(x - x_, y - y_);
    const double turn = std::abs(std::remainder(yaw - yaw_, 2 * std::numbers::pi));
    *duration = seconds >= 0 ? std::max(seconds, dt_) : std::max(d / person_.walking_speed, turn / person_.turning_speed) + dt_;
    queue_.front().duration = *duration;
  };
  a.update = [this, from, x, y, yaw](double s) {
    const double m = MinJerk(s);
    x_ = (*from)[0] + m * (x - (*from)[0]);
    y_ = (*from)[1] + m * (y - (*from)[1]);
    yaw_ = (*from)[2] + m * std::remainder(yaw - (*from)[2], 2 * std::numbers::pi);
  };
  queue_.push_back(std::move(a));
  return *this;
}

ScriptedOperator& ScriptedOperator::LookAt(const Eigen::Vector3d& p_S, double duration) {
  auto from = std::make_shared<std::array<double, 2>>();
  Push(duration, [this, from](double) { *from = {head_yaw_, head_pitch_}; },
       [this, from, p_S](double s) {
         const Eigen::Vector3d eye(x_, y_, eye_height_);
         const Eigen::Vector3d d = p_S - eye;
         const double yaw = std::remainder(std::atan2(d.y(), d.x()) - yaw_, 2 * std::numbers::pi);
         const double pitch = std::atan2(-d.z(), d.head<2>().norm());
         const double m = MinJerk(s);
         head_yaw_ = (*from)[0] + m * (yaw - (*from)[0]);
         head_pitch_ = (*from)[1] + m * (pitch - (*from)[1]);
       });
  return *this;
}

ScriptedOperator& ScriptedOperator::LookAhead(double duration) {
  auto from = std::make_shared<std::array<double, 2>>();
  Push(duration, [this, from](double) { *from = {head_yaw_, head_pitch_}; },
       [this, from](double s) {
         head_yaw_ = (1 - MinJerk(s)) * (*from)[0];
         head_pitch_ = (1 - MinJerk(s)) * (*from)[1];
       });
  return *this;
}

ScriptedOperator& ScriptedOperator::MoveGrip(int hand, std::function<RigidTransform(const RigidTransform&)> target,
                                             double duration) {
  auto from = std::make_shared<RigidTransform>();
  auto to = std::make_shared<RigidTransform>();
  Push(duration,
       [this, hand, from, to, target = std::move(target)](double) {
         *from = X_BG_[hand];
         *to = target(*from);
       },
       [this, hand, from, to](double s) { X_BG_[hand] = Interpolate(*from, *to, MinJerk(s)); });
  return *this;
}

ScriptedOperator& ScriptedOperator::Reach(int hand, const RigidTransform& X_SG, double duration) {
  // Held in the body frame afterwards.
  return MoveGrip(hand, [this, X_SG](const RigidTransform&) { return Body(x_, y_, yaw_).inverse() * X_SG; }, duration);
}

ScriptedOperator& ScriptedOperator::HoldUp(int hand, double x_max, double z_min, double duration) {
  return MoveGrip(hand, [x_max, z_min](const RigidTransform& now) {
    RigidTransform to = now;
    if (to.translation().z() < z_min) {
      to.translation().x() = std::min(to.translation().x(), x_max);
      to.translation().z() = z_min;
    }
    return to;
  }, duration);
}

ScriptedOperator& ScriptedOperator::DrawIn(int hand, double x_max, double duration) {
  return MoveGrip(hand, [x_max](const RigidTransform& now) {
    RigidTransform to = now;
    to.translation().x() = std::min(to.translation().x(), x_max);
    return to;
  }, duration);
}

ScriptedOperator& ScriptedOperator::Rest(int hand, double duration) {
  return MoveGrip(hand, [this, hand](const RigidTransform&) { return RestHand(person_, hand); }, duration);
}

ScriptedOperator& ScriptedOperator::Squeeze(int hand, double trigger, double duration) {
  auto from = std::make_shared<double>();
  Push(duration, [this, hand, from](double) { *from = trigger_[hand]; },
       [this, hand, from, trigger](double s) { trigger_[hand] = *from + MinJerk(s) * (trigger - *from); });
  return *this;
}

ScriptedOperator& ScriptedOperator::Stick(int hand, const Eigen::Vector2d& stick, double duration) {
  Push(duration, [this, hand, stick](double) { stick_[hand] = stick; },
       [this, hand, stick](double s) { stick_[hand] = s >= 1.0 ? Eigen::Vector2d::Zero() : stick; });
  return *this;
}

ScriptedOperator& ScriptedOperator::Crouch(double eye_height, double duration) {
  auto from = std::make_shared<double>();
  Push(duration, [this, from](double) { *from = eye_height_; },
       [this, from, eye_height](double s) { eye_height_ = *from + MinJerk(s) * (eye_height - *from); });
  return *this;
}

ScriptedOperator& ScriptedOperator::Press(int hand, bool button_a, double duration) {
  bool* button = button_a ? &button_a_[hand] : &button_b_[hand];
  Push(duration, [button](double) { *button = true; }, [button](double s) {
    if (s >= 1.0) *button = false;
  });
  return *this;
}

ScriptedOperator& ScriptedOperator::ResetArms() {
  Push(dt_, [this](double) { reset_ = true; }, [](double) {});
  return *this;
}

ScriptedOperator& ScriptedOperator::Calibrate(double raise, double lower) {
  const auto forward = [this](int h) {  // arms straight forward at shoulder height
    RigidTransform X = RigidTransform::Identity();
    X.translation() = Eigen::Vector3d(person_.arm_length, h == 0 ? 0.18 : -0.18, 0.936 * person_.height - 0.25);
    return X;
  };
  auto from = std::make_shared<std::array<RigidTransform, 2>>();
  const auto hold = [this, from](double) { std::copy(std::begin(X_BG_), std::end(X_BG_), from->begin()); };
  if (raise > 0) {
    Push(raise, hold,
         [this, from, forward](double s) {
           for (int h = 0; h < 2; ++h) X_BG_[h] = Interpolate((*from)[h], forward(h), MinJerk(s));
         });
  }
  Push(dt_, [this, forward](double) {
    calibrate_ = true;
    eye_height_ = 0.936 * person_.height;
    for (int h = 0; h < 2; ++h) X_BG_[h] = forward(h);
  }, [](double) {});
  if (lower > 0) {
    Push(lower, hold,
         [this, from](double s) {
           for (int h = 0; h < 2; ++h) X_BG_[h] = Interpolate((*from)[h], RestHand(person_, h), MinJerk(s));
         });
  }
  return *this;
}

ScriptedOperator& ScriptedOperator::Phase(int phase) {
  next_phase_ = phase;
  return *this;
}

ScriptedOperator& ScriptedOperator::Wait(double duration) {
  Push(duration, [](double) {}, [](double) {});
  return *this;
}

const OperatorInput& ScriptedOperator::Next() {
  reset_ = calibrate_ = false;
  if (!queue_.empty()) {
    if (!started_) {
      queue_.front().start(0.0);
      started_ = true;
      activity_time_ = 0;
    }
    activity_time_ += dt_;
    Activity& a = queue_.front();
    phase_ = a.phase;
    const bool finishing = activity_time_ >= a.duration - 1e-9;  // its last frame runs at s = 1 exactly
    a.update(finishing ? 1.0 : activity_time_ / a.duration);
    if (finishing) {
      queue_.pop_front();
      started_ = false;
    }
  }
  time_ += dt_;
  const RigidTransform X_SB = Body(x_, y_, yaw_);
  input_.time = time_;
  input_.headset_connected = true;
  RigidTransform X_BH = RigidTransform::Identity();
  X_BH.linear() = (Eigen::AngleAxisd(head_yaw_, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(head_pitch_, Eigen::Vector3d::UnitY()))
                      .toRotationMatrix();
  X_BH.translation() = Eigen::Vector3d(Noise(), Noise(), eye_height_ + Noise());
  input_.X_SH = X_SB * X_BH;
  for (int h = 0; h < 2; ++h) {
    ControllerInput& c = input_.hands[h];
    c.connected = true;
    c.X_SG = X_SB * X_BG_[h];
    c.X_SG.translation() += Eigen::Vector3d(Noise(), Noise(), Noise());
    c.trigger = trigger_[h];
    c.thumbstick = stick_[h];
    c.button_a = button_a_[h];
    c.button_b = button_b_[h];
  }
  input_.reset_arms = reset_;
  input_.calibrate = calibrate_;
  return input_;
}

void ScriptedOperator::Run(const std::function<void(const OperatorInput&)>& step) {
  while (!done()) step(Next());
}

}  // namespace deimos::embody
