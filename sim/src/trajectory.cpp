#include "skyforge/sim/trajectory.h"

#include <cstdio>

namespace skyforge::sim {

const char* TrajectoryWriter::header() {
  return "episode,t,x,y,z,vx,vy,vz,roll,pitch,yaw,ax,ay,az,mass,payload,extruding,"
         "target_x,target_y,target_z,waypoint,thrust,act_roll,act_pitch,act_thrust,wind_x,wind_y,"
         "wind_z,reward,end";
}

TrajectoryWriter::TrajectoryWriter(std::ostream& out) : out_(out) { out_ << header() << '\n'; }

void TrajectoryWriter::write(int episode, const EnvState& s, double reward) {
  const VehicleState& v = s.vehicle;
  const Vec3& t = s.cond.waypoints[s.waypoint_index];
  const Vec3 wind = s.cond.steady_wind + s.gust;
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "%d,%.4f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,"
                "%.9g,%.9g,%.9g,%zu,%.9g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.9g,%s",
                episode, s.time, v.position.x(), v.position.y(), v.position.z(), v.velocity.x(),
                v.velocity.y(), v.velocity.z(), v.euler[0], v.euler[1], v.euler[2], v.acceleration.x(),
                v.acceleration.y(), v.acceleration.z(), s.mass, s.payload, s.extruding ? 1 : 0, t.x(), t.y(),
                t.z(), s.waypoint_index, v.thrust, s.last_action[0], s.last_action[1], s.last_action[2],
                wind.x(), wind.y(), wind.z(), reward, to_string(s.end));
  out_ << buf << '\n';
}

}  // namespace skyforge::sim
