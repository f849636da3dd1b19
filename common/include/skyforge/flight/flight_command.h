/* Skyforge flight command: the one place where a measured state becomes a policy's observation
 * and a policy's action becomes a flight command. The simulator compiles this file (sim/env.cpp)
 * and skyforge_export copies it verbatim into every exported C header, so the exported
 * controller computes what the simulator flew by construction.
 *
 * Dependency-free C99 that is also valid C++ (17 and later): <math.h> only, no allocation, no
 * globals, every function static inline. All functions take the policy's constants as a
 * skyforge_fc_params (filled from the experiment config by the simulator, written as a constant
 * initializer by the exporter).
 *
 * Frames. World: x-y-z with z up (ENU). Rpy: ZYX Euler angles, R = Rz(yaw) Ry(pitch) Rx(roll);
 * positive pitch tilts the thrust towards +x, positive roll towards -y. The command frame is
 *   SKYFORGE_FC_WORLD    the world itself: the legacy layout, the yaw is part of the
 *                        observation and roll, pitch are commanded at the current yaw;
 *   SKYFORGE_FC_HEADING  the world turned by the held heading (the yaw setpoint, taken from the
 *                        first observation after a reset): every vector is expressed in it, the
 *                        attitude is observed as the thrust axis's tilt in it, and the yaw
 *                        itself is not observed. Rotating the whole world about z leaves the
 *                        observation and the command unchanged (yaw invariance).
 *
 * Observation slots, in this order where present (skyforge_fc_layout gives the indices):
 *   a      kinematic acceleration (gravity excluded), m/s^2       observe_acceleration
 *   d      target - position, m
 *   v      velocity, m/s
 *   roll, pitch   WORLD: ZYX Euler angles; HEADING: the thrust axis's tilt as the roll and
 *                 pitch that give it at the held heading, rad
 *   yaw    rad                                                     WORLD only
 *   z      height, m
 *   h1..hN the last N flown commands, newest first, normalised: roll / max_tilt,
 *          pitch / max_tilt, and the thrust as the action that gives it     history = N
 *   tanh(d / fine_error_scale)                                     observe_fine_error
 *   e      the disturbance estimate, m/s^2 (skyforge_fc_estimate_)  observe_disturbance
 *   r_v    a moving reference's velocity, m/s                      observe_reference
 *   r_1, r_2  where it will be reference_lookahead and twice that later, from where it is now, m
 *          (skyforge_fc_observe_reference; the printing task, sim/print.h)
 *
 * Action -> command (skyforge_fc_command), in the command frame:
 *  1. each component clamped to [-1, 1] (NaN -> 0); with tilt_disc the (roll, pitch) square is
 *     mapped onto the unit disc along rays (one to one: no plateau at the edge);
 *  2. ATTITUDE actions: roll, pitch = max_tilt times those; thrust from the thrust map (LINEAR:
 *     [-1, 1] onto [0, max_thrust]; HOVER: 0 is hover_thrust, linear to 0 and to max_thrust on
 *     either side; HOVER_AT_MASS: the same with the hover thrust of the current mass).
 *     ACCELERATION actions: a desired acceleration a = (max_accel_xy pitch, -max_accel_xy roll,
 *     max_accel_z thrust) and the thrust vector f = m (a - e) with e the disturbance estimate
 *     (gravity alone when it is not observed), brought into the envelope (no pull downwards,
 *     thrust within max_thrust keeping the vertical part first, tilt within max_tilt): an
 *     untrained policy (a = 0) holds still against everything the estimate has seen;
 *  3. the speed governor (max_speed > 0 and governor_rate > 0): a discrete control-barrier filter
 *     on the lead velocity w = v + L a, L = governor_lead horizontally (the attitude loop's
 *     lag) and governor_lead_z vertically (the motors'), which the velocity follows through
 *     the vehicle's lag: |w_next|^2 <= gamma max_speed^2 + (1 - gamma) |w|^2, gamma = rate * dt,
 *     w_next = w + dt (e + f / m) for the thrust vector f of the command, e everything but the
 *     thrust (gravity, drag, wind, extrusion, a thrust or mass the model gets wrong): the
 *     disturbance estimate when observed, else a - f_now / m (f_now: the last flown command's
 *     thrust along the measured attitude), else gravity and the modelled drag. A command
 *     that meets it (along its own thrust axis and the present one) passes bit for bit; else
 *     w_next is projected onto the allowed sphere (the smallest change of f), f brought back
 *     into the envelope (no pull downwards, thrust within max_thrust keeping the vertical part
 *     first, tilt within max_tilt), and the thrust kept where it meets the barrier along both
 *     axes (the thrust acts at once, the tilt through the attitude loop);
 *  4. the rate limit (history >= 1), applied before and inside step 3 so that the governor
 *     checks what is flown: the tilt moves at most max_tilt_rate * dt (as a vector) and the
 *     thrust at most max_thrust_rate * dt from the last flown command.
 * command = roll, pitch (rad, at the command frame's heading), 0 (the heading is held: no yaw
 * rate, no change of the yaw setpoint), thrust (N). skyforge_fc_record then keeps it as h1.
 */
#ifndef SKYFORGE_FLIGHT_COMMAND_H_
#define SKYFORGE_FLIGHT_COMMAND_H_

#include <math.h>

#ifdef __cplusplus
#define SKYFORGE_FC_F32(x) static_cast<float>(x)
#define SKYFORGE_FC_F64(x) static_cast<double>(x)
#else
#define SKYFORGE_FC_F32(x) ((float)(x))
#define SKYFORGE_FC_F64(x) ((double)(x))
#endif

#define SKYFORGE_FC_WORLD 0
#define SKYFORGE_FC_HEADING 1
#define SKYFORGE_FC_THRUST_LINEAR 0
#define SKYFORGE_FC_THRUST_HOVER 1
#define SKYFORGE_FC_THRUST_HOVER_AT_MASS 2
#define SKYFORGE_FC_MAX_HISTORY 3
#define SKYFORGE_FC_ACTION_ATTITUDE 0
#define SKYFORGE_FC_ACTION_ACCELERATION 1

/* Observation slots (skyforge_fc_layout maps each to its index, or -1). */
enum {
  SKYFORGE_FC_AX = 0, SKYFORGE_FC_AY, SKYFORGE_FC_AZ,
  SKYFORGE_FC_DX, SKYFORGE_FC_DY, SKYFORGE_FC_DZ,
  SKYFORGE_FC_VX, SKYFORGE_FC_VY, SKYFORGE_FC_VZ,
  SKYFORGE_FC_ROLL, SKYFORGE_FC_PITCH, SKYFORGE_FC_YAW, SKYFORGE_FC_Z,
  SKYFORGE_FC_H1_ROLL, SKYFORGE_FC_H1_PITCH, SKYFORGE_FC_H1_THRUST,
  SKYFORGE_FC_FINE_DX, SKYFORGE_FC_FINE_DY, SKYFORGE_FC_FINE_DZ,
  SKYFORGE_FC_H2_ROLL, SKYFORGE_FC_H2_PITCH, SKYFORGE_FC_H2_THRUST,
  SKYFORGE_FC_H3_ROLL, SKYFORGE_FC_H3_PITCH, SKYFORGE_FC_H3_THRUST,
  SKYFORGE_FC_DIST_X, SKYFORGE_FC_DIST_Y, SKYFORGE_FC_DIST_Z,
  SKYFORGE_FC_REF_VX, SKYFORGE_FC_REF_VY, SKYFORGE_FC_REF_VZ,
  SKYFORGE_FC_AHEAD1_X, SKYFORGE_FC_AHEAD1_Y, SKYFORGE_FC_AHEAD1_Z,
  SKYFORGE_FC_AHEAD2_X, SKYFORGE_FC_AHEAD2_Y, SKYFORGE_FC_AHEAD2_Z,
  SKYFORGE_FC_NUM_SLOTS
};

typedef struct skyforge_fc_params {
  /* observation */
  int frame;                 /* SKYFORGE_FC_WORLD or SKYFORGE_FC_HEADING */
  int observe_acceleration;  /* 1: the a slots */
  int history;               /* flown commands observed, 0..SKYFORGE_FC_MAX_HISTORY */
  int observe_fine_error;    /* 1: the tanh(d / s) slots */
  double fine_error_scale;   /* m */
  int observe_disturbance;   /* 1: the disturbance estimate's slots (needs observe_acceleration) */
  double disturbance_time;   /* s, its low-pass time constant */
  double motor_time;         /* s, the motors' time constant the estimate expects (0: thrust at once) */
  /* action -> command */
  int action_space;          /* SKYFORGE_FC_ACTION_ATTITUDE or SKYFORGE_FC_ACTION_ACCELERATION */
  double max_accel_xy;       /* m/s^2, the acceleration action's horizontal bound */
  double max_accel_z;        /* m/s^2, its vertical bound */
  int tilt_disc;             /* 1: the (roll, pitch) square onto the disc */
  double max_tilt;           /* rad */
  int thrust_map;            /* SKYFORGE_FC_THRUST_* */
  double max_thrust;         /* N */
  double hover_thrust;       /* N (SKYFORGE_FC_THRUST_HOVER) */
  double gravity;            /* m/s^2 */
  double dt;                 /* s, the control period */
  double max_tilt_rate;      /* rad/s, 0: no limit */
  double max_thrust_rate;    /* N/s, 0: no limit */
  /* speed governor: off unless max_speed > 0 and governor_rate > 0 */
  double max_speed;          /* m/s */
  double governor_rate;      /* 1/s */
  double governor_lead;      /* s, the horizontal lead of w = v + lead * a (0: w = v) */
  double governor_lead_z;    /* s, the vertical one (the thrust acts through the motors alone) */
  double drag_linear;        /* N s/m (used when the acceleration is not observed) */
  double drag_quadratic;     /* N s^2/m^2 */
  /* a moving reference (the printing task) */
  int observe_reference;     /* 1: the r_v, r_1, r_2 slots */
  double reference_lookahead;  /* s */
} skyforge_fc_params;

/* What a controller remembers between control periods. */
typedef struct skyforge_fc_state {
  int started;                                  /* the heading is taken */
  double yaw_setpoint;                          /* rad, the held heading */
  double history[SKYFORGE_FC_MAX_HISTORY][3];   /* normalised flown commands, [0] the last */
  double disturbance[3];                        /* m/s^2, world: the estimate (see the top) */
  double thrust_root;                           /* sqrt(N): the thrust the motors give now, as the
                                                   square root (the rotor speed follows first-order) */
} skyforge_fc_state;

static inline double skyforge_fc_clamp_(double x, double lo, double hi) {
  return x < lo ? lo : (x > hi ? hi : x);
}

/* The first slot (the roll) of history entry h (0: the last flown command). */
static inline int skyforge_fc_history_slot_(int h) {
  return h == 0 ? SKYFORGE_FC_H1_ROLL : (h == 1 ? SKYFORGE_FC_H2_ROLL : SKYFORGE_FC_H3_ROLL);
}

/* The index of each slot in the observation (-1: not in it); returns the observation's size. */
static inline int skyforge_fc_layout(const skyforge_fc_params* p, int index[SKYFORGE_FC_NUM_SLOTS]) {
  int n = 0, k, h;
  for (k = 0; k < SKYFORGE_FC_NUM_SLOTS; ++k) index[k] = -1;
  if (p->observe_acceleration)
    for (k = SKYFORGE_FC_AX; k <= SKYFORGE_FC_AZ; ++k) index[k] = n++;
  for (k = SKYFORGE_FC_DX; k <= SKYFORGE_FC_PITCH; ++k) index[k] = n++;
  if (p->frame == SKYFORGE_FC_WORLD) index[SKYFORGE_FC_YAW] = n++;
  index[SKYFORGE_FC_Z] = n++;
  for (h = 0; h < p->history && h < SKYFORGE_FC_MAX_HISTORY; ++h)
    for (k = 0; k < 3; ++k) index[skyforge_fc_history_slot_(h) + k] = n++;
  if (p->observe_fine_error)
    for (k = SKYFORGE_FC_FINE_DX; k <= SKYFORGE_FC_FINE_DZ; ++k) index[k] = n++;
  if (p->observe_disturbance && p->observe_acceleration)
    for (k = SKYFORGE_FC_DIST_X; k <= SKYFORGE_FC_DIST_Z; ++k) index[k] = n++;
  if (p->observe_reference)
    for (k = SKYFORGE_FC_REF_VX; k <= SKYFORGE_FC_AHEAD2_Z; ++k) index[k] = n++;
  return n;
}

static inline int skyforge_fc_obs_dim(const skyforge_fc_params* p) {
  int index[SKYFORGE_FC_NUM_SLOTS];
  return skyforge_fc_layout(p, index);
}

/* The hover thrust the map is centred on, N. */
static inline double skyforge_fc_hover_(const skyforge_fc_params* p, double mass) {
  const double h = p->thrust_map == SKYFORGE_FC_THRUST_HOVER_AT_MASS ? mass * p->gravity : p->hover_thrust;
  return h < p->max_thrust ? h : p->max_thrust;
}

/* Thrust (N) for a normalised thrust output a in [-1, 1], and back (clamped to [-1, 1]). */
static inline double skyforge_fc_thrust_of(const skyforge_fc_params* p, double a, double mass) {
  double h;
  if (p->thrust_map == SKYFORGE_FC_THRUST_LINEAR) return 0.5 * (a + 1.0) * p->max_thrust;
  h = skyforge_fc_hover_(p, mass);
  return a <= 0.0 ? h * (1.0 + a) : h + a * (p->max_thrust - h);
}

static inline double skyforge_fc_thrust_action(const skyforge_fc_params* p, double thrust, double mass) {
  double h, a;
  if (p->thrust_map == SKYFORGE_FC_THRUST_LINEAR) return skyforge_fc_clamp_(2.0 * thrust / p->max_thrust - 1.0, -1.0, 1.0);
  h = skyforge_fc_hover_(p, mass);
  a = thrust <= h ? thrust / h - 1.0 : (thrust - h) / fmax(1e-12, p->max_thrust - h);
  return skyforge_fc_clamp_(a, -1.0, 1.0);
}

/* Unit thrust axis of roll, pitch at heading yaw (ZYX), and the roll, pitch that give the
 * direction of f at that heading (f's norm is the thrust). */
static inline void skyforge_fc_axis(double roll, double pitch, double yaw, double b[3]) {
  const double bx = cos(roll) * sin(pitch), by = -sin(roll), c = cos(yaw), s = sin(yaw);
  b[0] = c * bx - s * by;
  b[1] = s * bx + c * by;
  b[2] = cos(roll) * cos(pitch);
}

static inline void skyforge_fc_attitude_for(const double f[3], double yaw, double* roll, double* pitch) {
  const double c = cos(yaw), s = sin(yaw);
  const double fx = c * f[0] + s * f[1], fy = -s * f[0] + c * f[1];
  *pitch = atan2(fx, f[2]);
  *roll = atan2(-fy, hypot(fx, f[2]));
}

/* Shrinks the horizontal part of f (its vertical part already in [0, max_thrust]) so that it
 * tilts at most max_tilt from vertical and |f| <= max_thrust. */
static inline void skyforge_fc_limit_horizontal(double f[3], double max_tilt, double max_thrust) {
  const double f_xy = hypot(f[0], f[1]);
  const double max_xy = fmin(f[2] * tan(max_tilt), sqrt(fmax(0.0, max_thrust * max_thrust - f[2] * f[2])));
  if (f_xy > max_xy) {
    f[0] *= max_xy / f_xy;
    f[1] *= max_xy / f_xy;
  }
}

/* Forgets the last flight: the heading is taken again at the next observation and the history
 * holds the hover command for `mass` (kg). */
static inline void skyforge_fc_reset(const skyforge_fc_params* p, skyforge_fc_state* s, double mass) {
  int h;
  s->started = 0;
  s->yaw_setpoint = 0.0;
  for (h = 0; h < SKYFORGE_FC_MAX_HISTORY; ++h) {
    s->history[h][0] = 0.0;
    s->history[h][1] = 0.0;
    s->history[h][2] = skyforge_fc_thrust_action(p, mass * p->gravity, mass);
  }
  s->disturbance[0] = 0.0;
  s->disturbance[1] = 0.0;
  s->disturbance[2] = -p->gravity;
  s->thrust_root = sqrt(fmax(0.0, skyforge_fc_thrust_of(p, s->history[0][2], mass)));
}

/* The disturbance estimate: everything but the thrust in the measured acceleration,
 * acc - T b / m (b: the measured thrust axis; T: the thrust the motors give now, the flown
 * commands through first-order rotor speeds of motor_time; so gravity, drag, wind, extrusion and
 * a thrust or mass the model gets wrong), low-pass filtered with disturbance_time so that what
 * the motor model misses (latency, another motor) averages out. */
static inline void skyforge_fc_estimate_(const skyforge_fc_params* p, skyforge_fc_state* s, const double acc[3],
                                         const double rpy[3], double mass, int first) {
  double b[3], thrust, beta;
  int k;
  if (!(p->observe_disturbance && p->observe_acceleration) || !(mass > 0.0)) return;
  thrust = s->thrust_root * s->thrust_root;
  skyforge_fc_axis(rpy[0], rpy[1], rpy[2], b);
  beta = first || !(p->disturbance_time > 0.0) ? 1.0 : fmin(1.0, p->dt / p->disturbance_time);
  for (k = 0; k < 3; ++k) {
    const double r = acc[k] - thrust * b[k] / mass;
    if (r == r) s->disturbance[k] += beta * (r - s->disturbance[k]);
  }
}

/* The raw observation (skyforge_fc_obs_dim floats) of a measured state at the current mass (kg);
 * the first call after a reset takes the heading (the measured yaw). */
static inline void skyforge_fc_observe(const skyforge_fc_params* p, skyforge_fc_state* s, const double pos[3],
                                       const double vel[3], const double acc[3], const double rpy[3],
                                       const double target[3], double mass, float* obs) {
  int index[SKYFORGE_FC_NUM_SLOTS], k, h, fresh = 0;
  double d[3], v[3], a[3], e[3], roll = rpy[0], pitch = rpy[1];
  if (!s->started) {
    s->started = 1;
    s->yaw_setpoint = rpy[2];
    fresh = 1;
  }
  skyforge_fc_estimate_(p, s, acc, rpy, mass, fresh);
  for (k = 0; k < 3; ++k) {
    d[k] = target[k] - pos[k];
    v[k] = vel[k];
    a[k] = acc[k];
    e[k] = s->disturbance[k];
  }
  if (p->frame == SKYFORGE_FC_HEADING) {
    const double c = cos(s->yaw_setpoint), sn = sin(s->yaw_setpoint);
    double b[3], t;
    t = c * d[0] + sn * d[1]; d[1] = -sn * d[0] + c * d[1]; d[0] = t;
    t = c * v[0] + sn * v[1]; v[1] = -sn * v[0] + c * v[1]; v[0] = t;
    t = c * a[0] + sn * a[1]; a[1] = -sn * a[0] + c * a[1]; a[0] = t;
    t = c * e[0] + sn * e[1]; e[1] = -sn * e[0] + c * e[1]; e[0] = t;
    skyforge_fc_axis(rpy[0], rpy[1], rpy[2] - s->yaw_setpoint, b);
    skyforge_fc_attitude_for(b, 0.0, &roll, &pitch);
  }
  skyforge_fc_layout(p, index);
  for (k = 0; k < 3; ++k) {
    if (index[SKYFORGE_FC_AX + k] >= 0) obs[index[SKYFORGE_FC_AX + k]] = SKYFORGE_FC_F32(a[k]);
    obs[index[SKYFORGE_FC_DX + k]] = SKYFORGE_FC_F32(d[k]);
    obs[index[SKYFORGE_FC_VX + k]] = SKYFORGE_FC_F32(v[k]);
    if (index[SKYFORGE_FC_FINE_DX + k] >= 0)
      obs[index[SKYFORGE_FC_FINE_DX + k]] = SKYFORGE_FC_F32(tanh(d[k] / p->fine_error_scale));
    if (index[SKYFORGE_FC_DIST_X + k] >= 0) obs[index[SKYFORGE_FC_DIST_X + k]] = SKYFORGE_FC_F32(e[k]);
  }
  obs[index[SKYFORGE_FC_ROLL]] = SKYFORGE_FC_F32(roll);
  obs[index[SKYFORGE_FC_PITCH]] = SKYFORGE_FC_F32(pitch);
  if (index[SKYFORGE_FC_YAW] >= 0) obs[index[SKYFORGE_FC_YAW]] = SKYFORGE_FC_F32(rpy[2]);
  obs[index[SKYFORGE_FC_Z]] = SKYFORGE_FC_F32(pos[2]);
  for (h = 0; h < p->history && h < SKYFORGE_FC_MAX_HISTORY; ++h)
    for (k = 0; k < 3; ++k) obs[index[skyforge_fc_history_slot_(h) + k]] = SKYFORGE_FC_F32(s->history[h][k]);
}

/* The reference slots (observe_reference), after skyforge_fc_observe of the same period: the
 * reference's velocity and the two look-ahead offsets (world), in the observation's frame. */
static inline void skyforge_fc_observe_reference(const skyforge_fc_params* p, const skyforge_fc_state* s,
                                                 const double ref_velocity[3], const double ahead1[3],
                                                 const double ahead2[3], float* obs) {
  int index[SKYFORGE_FC_NUM_SLOTS], k, j;
  const double* in[3] = {ref_velocity, ahead1, ahead2};
  const int first[3] = {SKYFORGE_FC_REF_VX, SKYFORGE_FC_AHEAD1_X, SKYFORGE_FC_AHEAD2_X};
  const double c = p->frame == SKYFORGE_FC_HEADING ? cos(s->yaw_setpoint) : 1.0;
  const double sn = p->frame == SKYFORGE_FC_HEADING ? sin(s->yaw_setpoint) : 0.0;
  if (!p->observe_reference) return;
  skyforge_fc_layout(p, index);
  for (j = 0; j < 3; ++j) {
    const double w[3] = {c * in[j][0] + sn * in[j][1], -sn * in[j][0] + c * in[j][1], in[j][2]};
    for (k = 0; k < 3; ++k) obs[index[first[j] + k]] = SKYFORGE_FC_F32(w[k]);
  }
}

/* The clamped normalised action: each component in [-1, 1] (NaN -> 0), the tilt pair mapped
 * onto the unit disc with tilt_disc. */
static inline void skyforge_fc_clamp_action(const skyforge_fc_params* p, const float action[3], double c[3]) {
  int i;
  for (i = 0; i < 3; ++i) {
    const double x = SKYFORGE_FC_F64(action[i]);
    c[i] = x != x ? 0.0 : skyforge_fc_clamp_(x, -1.0, 1.0);
  }
  if (p->tilt_disc) {
    const double r = hypot(c[0], c[1]);
    if (r > 0.0) {
      const double k = fmax(fabs(c[0]), fabs(c[1])) / r;
      c[0] *= k;
      c[1] *= k;
    }
  }
}

/* The tilt moved towards (roll, pitch) from the last flown command by at most
 * max_tilt_rate * dt (as a vector); nothing without a rate limit or a history. */
static inline void skyforge_fc_limit_tilt_(const skyforge_fc_params* p, const float* obs, const int* index, double* roll,
                                           double* pitch) {
  double r0, p0, step, dr, dp, n;
  if (index[SKYFORGE_FC_H1_ROLL] < 0 || !(p->max_tilt_rate > 0.0)) return;
  r0 = p->max_tilt * SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_H1_ROLL]]);
  p0 = p->max_tilt * SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_H1_PITCH]]);
  step = p->max_tilt_rate * p->dt;
  dr = *roll - r0;
  dp = *pitch - p0;
  n = hypot(dr, dp);
  if (n > step) {
    *roll = r0 + dr * (step / n);
    *pitch = p0 + dp * (step / n);
  }
}

/* The thrusts T >= 0 along unit direction b with |c + k T b|^2 <= r2: [*lo, *hi], empty (lo > hi)
 * when the line misses the ball. */
static inline void skyforge_fc_thrusts_inside_(const double c[3], double k, const double b[3], double r2, double* lo,
                                               double* hi) {
  const double beta = c[0] * b[0] + c[1] * b[1] + c[2] * b[2];
  const double disc = beta * beta - (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) + r2;
  if (disc < 0.0) {
    *lo = 1.0;
    *hi = 0.0;
  } else {
    const double root = sqrt(disc);
    *lo = fmax(0.0, (-beta - root) / k);
    *hi = (-beta + root) / k;
  }
}

/* The speed governor of step 3 above, with the rate limit of step 4 inside it (so that the
 * command it checks is the one flown): on the command (roll, pitch, thrust) at heading yaw, the
 * thrust within [t_lo, t_hi] (its rate limit). The thrust acts at once, along the attitude the
 * vehicle has now, while the tilt follows the command through the attitude loop: the thrust is
 * kept where the barrier holds along both the command's and the present thrust axis, else along
 * the present one, else at the slowest along it. */
static inline void skyforge_fc_govern_(const skyforge_fc_params* p, const float* obs, const int* index, double yaw,
                                       double mass, double t_lo, double t_hi, double* roll, double* pitch,
                                       double* thrust) {
  double v[3], w[3], c[3], f[3], b[3], b_now[3], v2 = 0.0, w2 = 0.0, n2 = 0.0, r2, k, gamma, t_now;
  double lo_n, hi_n, lo_c, hi_c, lo, hi;
  int i;
  if (!(p->max_speed > 0.0 && p->governor_rate > 0.0) || !(mass > 0.0)) return;
  for (i = 0; i < 3; ++i) {
    v[i] = SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_VX + i]]);
    v2 += v[i] * v[i];
  }
  if (!(v2 < 1e300)) return;
  t_now = index[SKYFORGE_FC_H1_THRUST] >= 0
              ? skyforge_fc_thrust_of(p, SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_H1_THRUST]]), mass)
              : mass * p->gravity;
  skyforge_fc_axis(SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_ROLL]]), SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_PITCH]]), yaw,
                   b_now);
  k = p->dt / mass;
  if (index[SKYFORGE_FC_AX] >= 0) {
    for (i = 0; i < 3; ++i) {
      const double a = SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_AX + i]]);
      w[i] = v[i] + (i == 2 ? p->governor_lead_z : p->governor_lead) * a;
      /* everything but the thrust: the disturbance estimate, else a - f_now / m */
      c[i] = w[i] + p->dt * (index[SKYFORGE_FC_DIST_X] >= 0 ? SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_DIST_X + i]])
                                                             : a - t_now * b_now[i] / mass);
    }
  } else {
    /* no acceleration observed: gravity and the airframe's drag in still air */
    const double kd = -(p->drag_linear + p->drag_quadratic * sqrt(v2));
    for (i = 0; i < 3; ++i) {
      w[i] = v[i];
      c[i] = v[i] + p->dt * (kd * v[i] / mass - (i == 2 ? p->gravity : 0.0));
    }
  }
  if (!(c[0] == c[0] && c[1] == c[1] && c[2] == c[2])) return;
  for (i = 0; i < 3; ++i) w2 += w[i] * w[i];
  gamma = fmin(1.0, p->governor_rate * p->dt);
  r2 = gamma * p->max_speed * p->max_speed + (1.0 - gamma) * w2;
  skyforge_fc_axis(*roll, *pitch, yaw, b);
  for (i = 0; i < 3; ++i) {
    const double x = c[i] + k * *thrust * b[i];
    f[i] = *thrust * b[i];
    n2 += x * x;
  }
  {
    double q = 0.0;
    for (i = 0; i < 3; ++i) q += (c[i] + k * *thrust * b_now[i]) * (c[i] + k * *thrust * b_now[i]);
    if (n2 <= r2 && q <= r2) return;
  }
  if (n2 > r2) {
    /* w_next onto the sphere of radius r (the smallest change of f), into the envelope, and
     * the tilt within its rate limit */
    const double scale = sqrt(r2 / n2);
    for (i = 0; i < 3; ++i) f[i] = ((c[i] + k * f[i]) * scale - c[i]) / k;
    f[2] = skyforge_fc_clamp_(f[2], 0.0, p->max_thrust);
    skyforge_fc_limit_horizontal(f, fmin(p->max_tilt, 1.5707963267948966 - 1e-9), p->max_thrust);
    skyforge_fc_attitude_for(f, yaw, roll, pitch);
    skyforge_fc_limit_tilt_(p, obs, index, roll, pitch);
    *thrust = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
    skyforge_fc_axis(*roll, *pitch, yaw, b);
  }
  skyforge_fc_thrusts_inside_(c, k, b_now, r2, &lo_n, &hi_n);
  skyforge_fc_thrusts_inside_(c, k, b, r2, &lo_c, &hi_c);
  lo = fmax(fmax(lo_n, lo_c), t_lo);
  hi = fmin(fmin(fmin(hi_n, hi_c), t_hi), p->max_thrust);
  if (lo <= hi) {
    *thrust = skyforge_fc_clamp_(*thrust, lo, hi);
    return;
  }
  lo = fmax(lo_n, t_lo);
  hi = fmin(fmin(hi_n, t_hi), p->max_thrust);
  if (lo <= hi) {
    *thrust = skyforge_fc_clamp_(*thrust, lo, hi);
    return;
  }
  *thrust = -(c[0] * b_now[0] + c[1] * b_now[1] + c[2] * b_now[2]) / k;  /* the slowest along b_now */
}

/* The flight command for `action`, computed from the raw observation `obs` it was taken on and
 * the current mass (kg): command = roll, pitch (rad), 0, thrust (N); see the top of this file. */
static inline void skyforge_fc_command(const skyforge_fc_params* p, const float* obs, const float action[3],
                                       double mass, double command[4]) {
  int index[SKYFORGE_FC_NUM_SLOTS];
  double c[3], roll, pitch, thrust, yaw, t_lo = 0.0, t_hi = p->max_thrust;
  skyforge_fc_layout(p, index);
  yaw = index[SKYFORGE_FC_YAW] >= 0 ? SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_YAW]]) : 0.0;
  skyforge_fc_clamp_action(p, action, c);
  if (p->action_space == SKYFORGE_FC_ACTION_ACCELERATION) {
    /* the desired acceleration (roll's part towards -y, pitch's towards +x, as the tilt it asks
     * for), less the disturbance estimate: f = m (a - e) cancels gravity, drag, wind and the
     * model's thrust and mass errors as far as the estimate knows them */
    double f[3], e[3] = {0.0, 0.0, -p->gravity};
    int i;
    if (index[SKYFORGE_FC_DIST_X] >= 0)
      for (i = 0; i < 3; ++i) e[i] = SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_DIST_X + i]]);
    f[0] = mass * (p->max_accel_xy * c[1] - e[0]);
    f[1] = mass * (-p->max_accel_xy * c[0] - e[1]);
    f[2] = skyforge_fc_clamp_(mass * (p->max_accel_z * c[2] - e[2]), 0.0, p->max_thrust);
    skyforge_fc_limit_horizontal(f, fmin(p->max_tilt, 1.5707963267948966 - 1e-9), p->max_thrust);
    skyforge_fc_attitude_for(f, yaw, &roll, &pitch);
    thrust = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  } else {
    roll = p->max_tilt * c[0];
    pitch = p->max_tilt * c[1];
    thrust = skyforge_fc_thrust_of(p, c[2], mass);
  }
  if (index[SKYFORGE_FC_H1_THRUST] >= 0 && p->max_thrust_rate > 0.0) {
    const double t0 = skyforge_fc_thrust_of(p, SKYFORGE_FC_F64(obs[index[SKYFORGE_FC_H1_THRUST]]), mass);
    t_lo = fmax(t_lo, t0 - p->max_thrust_rate * p->dt);
    t_hi = fmin(t_hi, t0 + p->max_thrust_rate * p->dt);
    thrust = skyforge_fc_clamp_(thrust, t_lo, t_hi);
  }
  skyforge_fc_limit_tilt_(p, obs, index, &roll, &pitch);
  skyforge_fc_govern_(p, obs, index, yaw, mass, t_lo, t_hi, &roll, &pitch, &thrust);
  command[0] = roll;
  command[1] = pitch;
  command[2] = 0.0;
  command[3] = skyforge_fc_clamp_(thrust, t_lo, t_hi);
}

/* Keeps the flown command (skyforge_fc_command's) as the newest history entry. */
static inline void skyforge_fc_record(const skyforge_fc_params* p, skyforge_fc_state* s, const double command[4],
                                      double mass) {
  int h, k;
  for (h = SKYFORGE_FC_MAX_HISTORY - 1; h > 0; --h)
    for (k = 0; k < 3; ++k) s->history[h][k] = s->history[h - 1][k];
  s->history[0][0] = command[0] / p->max_tilt;
  s->history[0][1] = command[1] / p->max_tilt;
  s->history[0][2] = skyforge_fc_thrust_action(p, command[3], mass);
  {
    /* the rotor speed (the thrust's root) over the period towards the command's */
    const double target = sqrt(fmax(0.0, command[3]));
    const double keep = p->motor_time > 0.0 ? exp(-p->dt / p->motor_time) : 0.0;
    s->thrust_root = target + (s->thrust_root - target) * keep;
  }
}

#endif /* SKYFORGE_FLIGHT_COMMAND_H_ */
