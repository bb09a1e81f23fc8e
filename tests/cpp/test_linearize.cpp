// Exact Jacobians (Model::linearize, linearize_closed_loop) against central differences of the
// right-hand side and against hand-derived entries.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "hsuv/controllers.hpp"
#include "hsuv/linearize.hpp"
#include "hsuv/scenario.hpp"

using namespace hsuv;

namespace {

/// Central differences of f: R^n -> R^m at x, step h_j = 1e-6 max(|x_j|, 1).
template <class F>
Eigen::MatrixXd central_differences(const F& f, const Eigen::VectorXd& x) {
  const Eigen::VectorXd f0 = f(x);
  Eigen::MatrixXd J(f0.size(), x.size());
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    const double h = 1e-6 * std::max(std::abs(x[j]), 1.0);
    Eigen::VectorXd xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    J.col(j) = (f(xp) - f(xm)) / (2.0 * h);
  }
  return J;
}

/// max |A - B| / max(|B|, scale) entry by entry, scale = 1e-6 of the largest entry.
double relative_error(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  const double scale = std::max(1e-6 * B.cwiseAbs().maxCoeff(), 1e-9);
  return ((A - B).cwiseAbs().array() / B.cwiseAbs().array().max(scale)).maxCoeff();
}

struct Point {
  const char* name;
  Vector6 x;
};

std::vector<Point> points() {
  Vector6 deep, crossing, air;
  deep << 30.0, 0.05, 0.2, 0.4, -8.0, 1.0;       // submerged
  crossing << 33.0, -0.03, 0.1, 0.6, 0.5, 2.0;   // the CB near the surface, hull half out
  air << 28.0, 0.08, -0.3, 0.5, 6.0, 5.0;        // clear of the water
  return {{"submerged", deep}, {"crossing", crossing}, {"air", air}};
}

}  // namespace

TEST(Linearize, PlantJacobiansMatchCentralDifferencesInEveryRegime) {
  for (DensityMode density : {DensityMode::Physical, DensityMode::Paper})
    for (double kappa : {0.0, 0.5}) {
      ModelOptions o;
      o.density = density;
      o.kappa = kappa;
      const Model model(VehicleParams{}, Environment{}, o);
      for (const Point& p : points()) {
        const double u = 0.07;
        const Model::Linearization lin = model.linearize(0.3, p.x, u);
        ASSERT_EQ(model.regime_of(p.x[4], p.x[3]), p.name[0] == 's' ? Regime::Submerged
                                                   : p.name[0] == 'c' ? Regime::Crossing : Regime::Air);
        const Eigen::MatrixXd A_fd = central_differences(
            [&](const Eigen::VectorXd& x) { return Eigen::VectorXd(model.derivatives(0.3, Vector6(x), u)); }, p.x);
        Eigen::VectorXd uu(1);
        uu << u;
        const Eigen::MatrixXd B_fd = central_differences(
            [&](const Eigen::VectorXd& d) { return Eigen::VectorXd(model.derivatives(0.3, p.x, d[0])); }, uu);
        EXPECT_LT(relative_error(lin.A, A_fd), 1e-6) << p.name << "\nA =\n" << lin.A << "\nfd =\n" << A_fd;
        EXPECT_LT(relative_error(lin.B, B_fd), 1e-6) << p.name;
        EXPECT_LT((lin.x_dot - model.derivatives(0.3, p.x, u)).cwiseAbs().maxCoeff(), 1e-12) << p.name;
      }
    }
}

TEST(Linearize, PlantJacobianHasTheHandDerivedEntries) {
  const Model model;
  Vector6 x;
  x << 30.0, 0.05, 0.2, 0.4, -8.0, 1.0;
  const Model::Linearization lin = model.linearize(0.0, x, 0.1);
  const double v = x[0], a = x[1], th = x[3];
  // theta_dot = omega
  EXPECT_EQ(lin.A.row(3), (Eigen::Matrix<double, 1, 6>() << 0, 0, 1, 0, 0, 0).finished());
  // x0_dot = v cos(theta - alpha), y0_dot = v sin(theta - alpha)
  EXPECT_NEAR(lin.A(4, 0), std::cos(th - a), 1e-15);
  EXPECT_NEAR(lin.A(4, 1), v * std::sin(th - a), 1e-13);
  EXPECT_NEAR(lin.A(4, 3), -v * std::sin(th - a), 1e-13);
  EXPECT_NEAR(lin.A(5, 0), std::sin(th - a), 1e-15);
  EXPECT_NEAR(lin.A(5, 1), -v * std::cos(th - a), 1e-13);
  EXPECT_NEAR(lin.A(5, 3), v * std::cos(th - a), 1e-13);
  // nothing depends on the horizontal position y0, and submerged nothing on the depth x0
  EXPECT_TRUE(lin.A.col(5).isZero(0.0));
  EXPECT_TRUE(lin.A.col(4).isZero(0.0));
  // the elevator enters omega_dot through g3 = L_g L_f h (eq. 4) and nothing kinematic
  const PitchChannel pc = model.f3_g3(0.0, x);
  EXPECT_NEAR(lin.B[2], pc.g3, 1e-12 * std::abs(pc.g3));
  EXPECT_EQ(lin.B[3], 0.0);
  EXPECT_EQ(lin.B[4], 0.0);
  EXPECT_EQ(lin.B[5], 0.0);
  // d omega_dot / d omega = w[1] v + w[4] v cos(alpha) of the fixed-medium form (plant.hpp)
  const FixedMediumT<double>& w = model.coefficients().wet;
  EXPECT_NEAR(lin.A(2, 2), w.w[1] * v + w.w[4] * v * std::cos(a), 1e-12 * std::abs(lin.A(2, 2)));
}

TEST(Linearize, ClosedLoopJacobiansMatchCentralDifferences) {
  for (ControllerKind kind :
       {ControllerKind::FeedbackLinearization, ControllerKind::SlidingMode, ControllerKind::AdaptiveBackstepping}) {
    for (const Point& p : points()) {
      ScenarioConfig c = scenarios::paper_fig3();
      c.perturbation = Perturbation{};
      c.controller.kind = kind;
      // physical density with the scheduled model where the fins have authority; in air the
      // paper's density (in physical density the elevator has none there and saturates)
      const bool air = p.name[0] == 'a';
      c.model.density = air ? DensityMode::Paper : DensityMode::Physical;
      c.controller.model = air ? ControllerModel::Water : ControllerModel::Scheduled;
      const Simulator sim = make_simulator(c);
      const Model& plant = sim.plant();
      const auto& law = static_cast<const ModelBasedController&>(sim.controller());
      const int nc = law.num_states();
      Eigen::VectorXd s(8 + nc);
      s.head<6>() = p.x;
      s[6] = p.x[3] - 0.01;
      s[7] = p.x[2] + 0.02;
      for (int j = 0; j < nc; ++j) s[8 + j] = 0.1 * (j + 1);
      const double t = 1.3;
      const ClosedLoopLinearization lin = linearize_closed_loop(sim, t, s);
      ASSERT_FALSE(lin.saturated) << p.name;
      // The closed loop in double from the public API: the law's command (continuous control,
      // saturated) into Model::derivatives, the reference model, the controller's rates.
      auto rhs = [&](const Eigen::VectorXd& st, double theta_c) {
        const Vector6 x = st.head<6>();
        const Vector6 xb = Model::to_body(x);
        ControlInput in;
        in.t = t;
        in.kin = Kinematics::of_body(xb.data());
        in.x = x;
        in.regime = plant.regime_of(x[4], x[3]);
        in.in_air = in.regime == Regime::Air;
        in.theta_c = theta_c;
        in.z1r = st[6];
        in.z2r = st[7];
        in.z2r_dot = -c.reference.k1 * in.z1r - c.reference.k2 * in.z2r + c.reference.k1 * theta_c;
        double xc_dot[5] = {};
        const ControlOutput out = law.evaluate(in, st.data() + 8, xc_dot);
        const double dmax = plant.vehicle().delta_max;
        Eigen::VectorXd r(st.size());
        r.head<6>() = plant.derivatives(t, x, std::clamp(out.delta_cmd, -dmax, dmax));
        r[6] = in.z2r;
        r[7] = in.z2r_dot;
        for (int j = 0; j < nc; ++j) r[8 + j] = xc_dot[j];
        return r;
      };
      const double theta_c = sim.command().value(t);
      EXPECT_LT((lin.state_dot - rhs(s, theta_c)).cwiseAbs().maxCoeff(), 1e-10) << p.name << " " << law.name();
      const Eigen::MatrixXd A_fd = central_differences([&](const Eigen::VectorXd& st) { return rhs(st, theta_c); }, s);
      Eigen::VectorXd tc(1);
      tc << theta_c;
      const Eigen::MatrixXd B_fd = central_differences([&](const Eigen::VectorXd& v) { return rhs(s, v[0]); }, tc);
      EXPECT_LT(relative_error(lin.A, A_fd), 1e-5) << p.name << " " << law.name() << "\n" << lin.A << "\nfd\n" << A_fd;
      EXPECT_LT(relative_error(lin.B, B_fd), 1e-5) << p.name << " " << law.name();
      // the reference model's rows are exact: z1r_dot = z2r, z2r_dot = -k1 z1r - k2 z2r + k1 theta_c
      EXPECT_EQ(lin.A(6, 7), 1.0);
      EXPECT_EQ(lin.A(7, 6), -c.reference.k1);
      EXPECT_EQ(lin.A(7, 7), -c.reference.k2);
      EXPECT_EQ(lin.B[7], c.reference.k1);
    }
  }
}

TEST(Linearize, ClosedLoopStateDotIsTheSimulatorsRightHandSide) {
  // With the command as a function of time the point is the simulator's: its x_dot equals the
  // plant's derivatives at the saturated command the controller gives.
  const ScenarioConfig c = scenarios::paper_fig2();
  const Simulator sim = make_simulator(c);
  Eigen::VectorXd s(8 + sim.controller().num_states());
  s.setZero();
  s.head<6>() = c.x0;
  s[6] = c.x0[3];
  s[7] = c.x0[2];
  const ClosedLoopLinearization lin = linearize_closed_loop(sim, 0.0, s);
  const Vector6 expected = sim.plant().derivatives(0.0, c.x0, lin.delta_e);
  EXPECT_LT((lin.state_dot.head<6>() - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(lin.states.size(), static_cast<std::size_t>(s.size()));
  EXPECT_THROW(linearize_closed_loop(sim, 0.0, s.head(5)), std::invalid_argument);
}
