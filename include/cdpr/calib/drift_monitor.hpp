// Drift monitor: notices when the calibrated geometry no longer fits the robot, from what the
// loop already measures. Every observation is the camera-measured pose beside the pose the model
// gives for the motor steps the board holds; their difference is the model error there. A
// parameter change (a cable creeping, a drum slipping, a cable wound onto another layer, an anchor
// moving, the camera bumped) makes that error a known function of the pose, linear for small
// changes: e(p) = A(p) dtheta. A Kalman filter on the parameter changes (a random walk, so slow
// drift is followed) estimates dtheta with its covariance, a CUSUM on the normalised innovations
// says when the error jumped, and a trend of the estimate over the window says how fast it drifts.
//
// Pure computation (no I/O, no threads): feed it from one thread. An update costs one forward
// kinematics per model parameter (16), well below a frame period; the report's names are
// strings, so it belongs on a worker thread, not in the control tick.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "cdpr/core/result.hpp"
#include "cdpr/robot/robot_model.hpp"

namespace cdpr::calib {

/// The parameter changes the monitor estimates, in this order: length_at_zero_steps_mm[0..3]
/// (mm), effective_diameter_mm[0..3] (percent), anchors_mm[0..3] x and y (mm), camera x, y (mm)
/// and camera rotation (mrad, about the home pose).
inline constexpr int kDriftParameters = 19;
/// Index of the first of each kind among them.
inline constexpr int kDriftFirstDiameter = 4, kDriftFirstAnchor = 8, kDriftFirstCamera = 16;

/// How much each parameter may drift, and how the tests decide.
struct DriftMonitorOptions {
  /// Prior 1-sigma of each change right after a calibration (what the calibration left open).
  double length_prior_mm = 0.3;
  double diameter_prior_percent = 0.05;
  double anchor_prior_mm = 0.3;
  double camera_prior_mm = 0.5;
  double camera_rotation_prior_mrad = 0.5;
  /// Random-walk rate (1-sigma per sqrt(hour)) each parameter may wander: lets the filter follow
  /// slow drift instead of averaging it away, while a sudden change still stands out against
  /// the uncertainty the filter has settled to.
  double length_walk_mm_per_sqrt_h = 0.3;
  double diameter_walk_percent_per_sqrt_h = 0.03;
  double anchor_walk_mm_per_sqrt_h = 0.2;
  double camera_walk_mm_per_sqrt_h = 0.3;
  double camera_rotation_walk_mrad_per_sqrt_h = 0.3;
  /// What the 19 parameters cannot explain (the calibration's own residual pattern, the camera's
  /// correlated noise): added in quadrature to each observation's sigma.
  double model_floor_mm = 0.03;
  /// An observation whose normalised innovation squared exceeds this is not used to update the
  /// estimate (an outlier) but counts toward a jump; each observation adds at most `nis_cap`.
  double outlier_nis = 40.0;
  double nis_cap = 30.0;
  /// CUSUM on the normalised innovation squared (2 degrees of freedom, mean 2): allowance above
  /// the mean and the threshold that says "jump".
  double cusum_allowance = 3.0;
  double cusum_threshold = 60.0;
  /// A parameter is named when its estimate is this many sigma away from zero, and only when
  /// its sigma is at most this many prior sigmas (the poses seen determine it).
  double named_sigma = 4.0;
  double max_named_sigma_of_prior = 1.0;
  /// Until the reference is taken the prior is this many times wider.
  double settle_prior_scale = 20.0;
  /// Observations after a calibration (or a jump) before the reference estimate is taken:
  /// changes are judged against it.
  int settle_observations = 200;
  /// "drifting" needs a named parameter whose rate is this many sigma away from zero.
  double trend_sigma = 6.0;
  /// After a jump the filter is reopened; the verdict stays "jump" this long.
  double jump_hold_s = 60.0;
  /// Observations are used only where the model's lengths at the steps are consistent (every
  /// cable taut: its forward kinematics' largest residual at most this), i.e. at a pose the
  /// model commanded. Steps left from power-up or a deliberately slackened cable are not such
  /// poses: the platform hangs on fewer cables, away from the model's least-squares pose.
  double max_length_residual_mm = 0.05;
};

/// One measurement at a pose the model commanded.
struct DriftObservation {
  double t_s = 0;
  MotorSteps steps{};                ///< the steps the board holds (its reported position)
  Eigen::Vector2d measured_mm{0, 0};  ///< camera-measured effector pose
  Eigen::Vector2d sigma_mm{0.02, 0.02};  ///< its 1-sigma per axis
};

enum class DriftVerdict { fine, drifting, jump };
const char* to_string(DriftVerdict v);

/// One named parameter, or pair (an anchor's x and y, the camera's x and y): its change since
/// the reference (the estimate once settled after the calibration, or from before the last jump)
/// if it alone had changed, 1-sigma, and its rate when it changes along a ramp.
struct DriftParameter {
  std::string name;   ///< "length_at_zero_steps_mm[2]", "anchors_mm[3]", "camera_mm", ...
  std::string unit;   ///< "mm", "%", "mrad"
  int dimension = 1;  ///< 1, or 2 for an (x, y) pair
  Eigen::Vector2d change{0, 0};
  Eigen::Vector2d sigma{0, 0};
  Eigen::Vector2d rate_per_h{0, 0};  ///< zero unless it drifts
  Eigen::Vector2d rate_sigma_per_h{0, 0};
  double score = 0;  ///< how strongly the data say it changed, in sigma
  int first_parameter = -1;  ///< index of its first component among the monitor's parameters
};

struct DriftReport {
  DriftVerdict verdict = DriftVerdict::fine;
  std::vector<DriftParameter> named;  ///< the parameters whose change is significant, largest first
  double cusum = 0;                   ///< the jump statistic now
  double model_error_mm = 0;          ///< |measured - model| of the last observation
  int observations = 0;
  int skipped_inconsistent = 0;       ///< observations not used: the model's lengths disagree there
  std::string message;                ///< one line: "fine", "drifting: length_at_zero_steps_mm[1] ..."
};

/// The monitor. Construct after a calibration (the model is the calibrated one).
class DriftMonitor {
 public:
  static Result<DriftMonitor> create(const RobotModel& model, const DriftMonitorOptions& options = {});

  /// One observation; returns the report after it.
  const DriftReport& update(const DriftObservation& obs);
  const DriftReport& report() const { return report_; }
  /// The model it watches (the calibrated one).
  const RobotModel& model() const { return model_; }
  using Vector = Eigen::Matrix<double, kDriftParameters, 1>;
  using Matrix = Eigen::Matrix<double, kDriftParameters, kDriftParameters>;
  using Sensitivity = Eigen::Matrix<double, 2, kDriftParameters>;
  /// The estimated change of every parameter and its covariance.
  const Vector& estimate() const { return theta_; }
  const Matrix& covariance() const { return p_; }
  /// The sensitivity A(p) of the model error to each parameter at the motor steps `steps`, and
  /// the model's pose there.
  Sensitivity sensitivity(const MotorSteps& steps, Eigen::Vector2d& model_pose_mm) const;
  static std::string parameter_name(int j);
  /// Back to "just calibrated" (after a recalibration was applied).
  void reset();

 private:
  DriftMonitor(const RobotModel& model, std::vector<RobotModel> perturbed, const DriftMonitorOptions& options);
  /// sensitivity() at the model's pose `p0` for these steps, already known.
  Sensitivity sensitivity_at(const MotorSteps& steps, const Eigen::Vector2d& p0) const;
  void predict(double t_s);
  /// Kalman update; returns the normalised innovation squared (the update is skipped for outliers).
  double correct(const Sensitivity& a, const Eigen::Vector2d& e, const Eigen::Vector2d& sigma);
  void on_jump(double t_s);
  /// Per parameter group, what the errors since the reference say if that group alone had
  /// changed (a step, or a ramp): normal equations of [A_g, tau A_g] against e - A theta_ref.
  struct Isolation {
    Eigen::Matrix4d n = Eigen::Matrix4d::Zero();
    Eigen::Vector4d b = Eigen::Vector4d::Zero();
  };
  static constexpr int kGroups = 14;
  void accumulate(const Sensitivity& a, const Eigen::Vector2d& e, const Eigen::Vector2d& sigma, double t_s);
  void take_reference(double t_s);
  DriftParameter isolate(int group, double t_s, double& ramp_gain) const;
  void build_report(double t_s, double model_error_mm);

  RobotModel model_;
  std::vector<RobotModel> perturbed_;  ///< one per model parameter (lengths, drums, anchors)
  DriftMonitorOptions options_;
  Vector theta_ = Vector::Zero();
  Matrix p_ = Matrix::Zero();
  Vector prior_sigma_ = Vector::Zero();
  Vector walk_per_s_ = Vector::Zero();  ///< variance added per second
  Eigen::Vector2d guess_mm_{0, 0};      ///< forward kinematics start: the previous pose
  double last_t_s_ = -1;
  double cusum_ = 0;
  double jump_until_s_ = -1;
  bool jumped_ = false;  ///< a jump since the last reset: the model no longer fits
  int observations_ = 0;
  Vector theta_ref_ = Vector::Zero();
  double ref_t_s_ = -1;  ///< when the reference was taken (< 0: not yet)
  int since_reference_ = 0;
  std::array<Isolation, kGroups> iso_{};
  DriftReport report_;
};

}  // namespace cdpr::calib
