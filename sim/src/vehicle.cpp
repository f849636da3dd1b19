#include "skyforge/sim/vehicle.h"

#include <cmath>
#include <stdexcept>

#include "skyforge/sim/guidance_model.h"
#include "skyforge/sim/rotor_model.h"

namespace skyforge::sim {

std::unique_ptr<VehicleModel> make_vehicle(const config::Sim& cfg) {
  switch (cfg.model()) {
    case config::Sim::GUIDANCE:
      return std::make_unique<GuidanceModel>(cfg);
    case config::Sim::ROTOR:
      return std::make_unique<RotorModel>(cfg);
  }
  throw std::invalid_argument("sim.model: unknown vehicle model " + std::to_string(cfg.model()));
}

Quat quat_from_euler(double roll, double pitch, double yaw) {
  return Quat(Eigen::AngleAxisd(yaw, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch, Vec3::UnitY()) *
              Eigen::AngleAxisd(roll, Vec3::UnitX()));
}

Vec3 euler_from_quat(const Quat& q) {
  const double w = q.w(), x = q.x(), y = q.y(), z = q.z();
  const double roll = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  const double sp = std::clamp(2.0 * (w * y - z * x), -1.0, 1.0);
  const double pitch = std::asin(sp);
  const double yaw = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  return {roll, pitch, yaw};
}

}  // namespace skyforge::sim
