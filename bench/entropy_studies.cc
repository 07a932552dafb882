// Entropy studies: the measurements behind docs/entropy.md's choice of bins, spline, blur,
// filter, border, occluder radius and Hessian terms. Each renders views (the synthetic plane, and
// the lion and the cathedral of ../shared/data when present), compares the analytic derivatives
// of EntropyEvaluator with central differences over re-rendered views, and prints a table (some
// also write CSVs to $AUTOTOUR_STUDY_DIR, default /tmp). Measurements, not assertions: the
// asserted versions are in src/autotour/features/entropy_test.cc. Usage:
//   entropy_studies STUDY...    (STUDY: one of the names below, or "all"; none: the list)
// e.g. AUTOTOUR_STUDY_DIR=/tmp/s build/bench/entropy_studies sweeps     (CSV, ~10 min)
// Filters: AUTOTOUR_STUDY_VIEW=NAME (one view), AUTOTOUR_STUDY_SETTING=",a,b,",
// AUTOTOUR_STUDY_CANDIDATES=",16/cubic/2,32/cubic/2,"; AUTOTOUR_SHARED_DATA=DIR for the scans;
// AUTOTOUR_PRINT_HESSIANS=1 prints the Hessians compared.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "autotour/camera/intrinsics.h"
#include "autotour/camera/pose5.h"
#include "autotour/features/entropy.h"
#include "autotour/features/entropy_test_views.h"
#include "autotour/io/image_io.h"
#include "autotour/render/splat_renderer.h"

namespace autotour::features {
namespace {

using entropy_views::Cosine;
using entropy_views::Format;
using entropy_views::HessianAgreement;
using entropy_views::kPlanePose;
using entropy_views::kPlanePose2;
using entropy_views::LoadScene;
using entropy_views::MedianDepth;
using entropy_views::Plane;
using entropy_views::Scene;
using entropy_views::StepScaledCosine;
using entropy_views::ViewProbe;

// The shared scans: $AUTOTOUR_SHARED_DATA, else ../shared/data beside the source tree (as the
// tests find them); nullopt when absent (the studies then use the synthetic views only).
std::optional<std::string> SharedDataDir() {
  const char* env = std::getenv("AUTOTOUR_SHARED_DATA");
  const std::string dir = (env != nullptr && *env != '\0') ? env : AUTOTOUR_DEFAULT_SHARED_DATA;
  if (!std::filesystem::is_directory(dir)) return std::nullopt;
  return dir;
}

// Where the studies write their CSVs.
std::string StudyDir() {
  const char* d = std::getenv("AUTOTOUR_STUDY_DIR");
  return d != nullptr ? d : "/tmp";
}

struct StudyView {
  std::string name;
  const Scene* scene;
  Pose5 q;
};

void CosineAgainstStepAndSettings() {
  const Scene plane = Plane();
  const Scene small_plane = Plane(1.6, 1.2);
  std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane-silhouette", &small_plane,
       Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane2", &plane, Pose5{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)}}};
  Scene lion, cathedral;
  if (const auto dir = SharedDataDir()) {
    lion = LoadScene(*dir + "/statue_lion_takanawa/lion_takanawa.ply");
    views.push_back(
        {"lion", &lion, Pose5{Eigen::Vector3d(-2.9, 0, 0), DegToRad(90), DegToRad(-5)}});
    views.push_back(
        {"lion2", &lion, Pose5{Eigen::Vector3d(-3.6, 0.5, -0.3), DegToRad(75), DegToRad(-10)}});
    cathedral = LoadScene(*dir + "/cathedral_sibenik/sibenik.ply");
    views.push_back(
        {"cathedral", &cathedral, Pose5{Eigen::Vector3d(-17, 0, 1.6), 0.0, DegToRad(5)}});
    views.push_back({"cathedral2", &cathedral,
                     Pose5{Eigen::Vector3d(-8, 1.5, 2.0), DegToRad(30), DegToRad(10)}});
  }
  std::ofstream csv(StudyDir() + "/entropy_cosine.csv");
  csv << "view,setting,bins,spline,blur,filter,occluder,step_px,h_t,h_r,cosine,scaled_cosine,E\n";
  struct Setting {
    std::string name;
    EntropyOptions o;
  };
  std::vector<Setting> settings;
  auto add = [&](const std::string& name, int bins, SplineOrder sp, double blur, int occ) {
    EntropyOptions o;
    o.bins = bins;
    o.spline = sp;
    o.blur_sigma = blur;
    o.occluder_radius = occ;
    settings.push_back({name, o});
  };
  add("default", EntropyOptions{}.bins, EntropyOptions{}.spline, EntropyOptions{}.blur_sigma,
      EntropyOptions{}.occluder_radius);
  for (const GradientFilter filter :
       {GradientFilter::kCentral, GradientFilter::kGaussianDerivative}) {
    for (const int bins : {8, 16, 32, 64}) {
      for (const double blur : {1.0, 1.5, 2.0, 3.0}) {
        add("grid", bins, SplineOrder::kCubic, blur, 2);
        settings.back().o.filter = filter;
      }
    }
  }
  for (const int bins : {8, 16, 32}) {
    add("grid", bins, SplineOrder::kQuadratic, 2.0, 2);
    add("grid", bins, SplineOrder::kCubic, 0.0, 2);
  }
  for (const int occ : {0, 1, 3, 4, 6}) add("occluder", 16, SplineOrder::kCubic, 2.0, occ);
  const char* only = std::getenv("AUTOTOUR_STUDY_VIEW");
  const char* only_setting = std::getenv("AUTOTOUR_STUDY_SETTING");
  for (const StudyView& view : views) {
    if (only != nullptr && view.name != only) continue;
    for (const Setting& setting : settings) {
      // AUTOTOUR_STUDY_SETTING=",a,b," runs only the settings named a and b.
      if (only_setting != nullptr &&
          std::string(only_setting).find("," + setting.name + ",") == std::string::npos) {
        continue;
      }
      ViewProbe probe(*view.scene, setting.o);
      const EntropyResult r = probe.Analytic(view.q);
      const double z = MedianDepth(probe.frame()), fx = view.scene->intrinsics.fx;
      const std::vector<double> steps = setting.name == "default"
                                            ? std::vector<double>{0.25, 0.5, 1, 2, 3, 4, 6, 8, 12}
                                            : std::vector<double>{2, 4};
      for (const double px : steps) {
        const double h_t = px * z / fx, h_r = px / fx;
        const Vector5d fd = probe.FiniteDiffGrad5(view.q, h_t, h_r);
        const double c = Cosine(r.grad5, fd), cs = StepScaledCosine(r.grad5, fd, h_t, h_r, 3);
        std::printf(
            "%-17s %-10s %2d %-9s %.1f %-8.8s occ %d px %5.2f  cos %.4f scaled %.4f  E %.4f  "
            "analytic [%s] fd [%s]\n",
            view.name.c_str(), setting.name.c_str(), setting.o.bins, ToString(setting.o.spline),
            setting.o.blur_sigma, ToString(setting.o.filter), setting.o.occluder_radius, px, c, cs,
            r.entropy, Format(r.grad5).c_str(), Format(fd).c_str());
        csv << view.name << "," << setting.name << "," << setting.o.bins << ","
            << ToString(setting.o.spline) << "," << setting.o.blur_sigma << ","
            << ToString(setting.o.filter) << "," << setting.o.occluder_radius << "," << px << ","
            << h_t << "," << h_r << "," << c << "," << cs << "," << r.entropy << "\n";
      }
    }
  }
}

// The Hessian choices against differences of the analytic gradient over re-rendered views.
void Hessians() {
  const Scene plane = Plane();
  std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane2", &plane, Pose5{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)}}};
  Scene lion, cathedral;
  if (const auto dir = SharedDataDir()) {
    lion = LoadScene(*dir + "/statue_lion_takanawa/lion_takanawa.ply");
    views.push_back(
        {"lion", &lion, Pose5{Eigen::Vector3d(-2.9, 0, 0), DegToRad(90), DegToRad(-5)}});
    views.push_back(
        {"lion2", &lion, Pose5{Eigen::Vector3d(-3.6, 0.5, -0.3), DegToRad(75), DegToRad(-10)}});
    cathedral = LoadScene(*dir + "/cathedral_sibenik/sibenik.ply");
    views.push_back(
        {"cathedral", &cathedral, Pose5{Eigen::Vector3d(-17, 0, 1.6), 0.0, DegToRad(5)}});
    views.push_back({"cathedral2", &cathedral,
                     Pose5{Eigen::Vector3d(-8, 1.5, 2.0), DegToRad(30), DegToRad(10)}});
  }
  for (const StudyView& view : views) {
    for (const double blur : {2.0, 3.0}) {
      for (const HessianTerms t : {HessianTerms::kSecondOrderImage, HessianTerms::kFirstOrderImage,
                                   HessianTerms::kProbability}) {
        EntropyOptions o;
        o.blur_sigma = blur;
        o.hessian = t;
        HessianAgreement(*view.scene, view.q, o, view.name);
      }
    }
  }
}

// E along a pan sweep and along a sideways translation, for several settings.
void Sweeps() {
  const Scene plane = Plane();
  const Scene small_plane = Plane(1.6, 1.2);
  std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane-silhouette", &small_plane,
       Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}}};
  Scene lion, cathedral;
  if (const auto dir = SharedDataDir()) {
    lion = LoadScene(*dir + "/statue_lion_takanawa/lion_takanawa.ply");
    views.push_back(
        {"lion", &lion, Pose5{Eigen::Vector3d(-2.9, 0, 0), DegToRad(90), DegToRad(-5)}});
    cathedral = LoadScene(*dir + "/cathedral_sibenik/sibenik.ply");
    views.push_back(
        {"cathedral", &cathedral, Pose5{Eigen::Vector3d(-17, 0, 1.6), 0.0, DegToRad(5)}});
  }
  const char* only = std::getenv("AUTOTOUR_STUDY_VIEW");
  std::ofstream csv(StudyDir() + "/entropy_sweeps.csv");
  csv << "view,setting,sweep,offset,E,dEdq_analytic\n";
  struct Setting {
    std::string name;
    int bins;
    SplineOrder spline;
    double blur;
  };
  // The default, then one parameter changed at a time (the names docs/entropy.md's script reads).
  const std::vector<Setting> settings = {
      {"default", 16, SplineOrder::kCubic, 2.0},         {"bins8", 8, SplineOrder::kCubic, 2.0},
      {"bins24", 24, SplineOrder::kCubic, 2.0},          {"bins32", 32, SplineOrder::kCubic, 2.0},
      {"quadratic16", 16, SplineOrder::kQuadratic, 2.0}, {"blur1_16", 16, SplineOrder::kCubic, 1.0},
      {"blur0_16", 16, SplineOrder::kCubic, 0.0}};
  const char* only_setting = std::getenv("AUTOTOUR_STUDY_SETTING");
  for (const StudyView& view : views) {
    if (only != nullptr && view.name != only) continue;
    for (const Setting& st : settings) {
      // AUTOTOUR_STUDY_SETTING=",a,b," runs only the settings named a and b.
      if (only_setting != nullptr &&
          std::string(only_setting).find("," + st.name + ",") == std::string::npos)
        continue;
      EntropyOptions o;
      o.bins = st.bins;
      o.spline = st.spline;
      o.blur_sigma = st.blur;
      ViewProbe probe(*view.scene, o);
      // Pan: +-10 degrees in 0.05 degree steps (0.24 px of image motion per step).
      for (int k = -200; k <= 200; ++k) {
        Vector5d dq = Vector5d::Zero();
        dq[3] = DegToRad(0.05 * k);
        const EntropyResult r = probe.Analytic(view.q + dq);
        csv << view.name << "," << st.name << ",pan_deg," << 0.05 * k << "," << r.entropy << ","
            << -r.grad5[3] * kRadPerDeg << "\n";
      }
      // Sideways along the camera's right axis: +-0.4 m in 4 mm steps.
      const CameraAxes axes = AxesInWorld(view.q, view.scene->frame);
      for (int k = -100; k <= 100; ++k) {
        Pose5 q = view.q;
        q.eye += axes.right * (0.004 * k);
        const EntropyResult r = probe.Analytic(q);
        const Vector5d& g = r.grad5;
        csv << view.name << "," << st.name << ",right_m," << 0.004 * k << "," << r.entropy << ","
            << -(g.head<3>().dot(axes.right)) << "\n";
      }
      std::printf("%s %s done\n", view.name.c_str(), st.name.c_str());
      std::fflush(stdout);
    }
  }
}

// A textured rectangle on white background (a silhouette), drawn with exact area coverage so that
// E is a continuous function of the sub-pixel shift delta; the mean over one pixel of shift of the
// analytic dE/ddelta (through grad6 and L_u at depth 2) against (E(1) - E(0)), per filter.
void SilhouetteModel() {
  const int w = 160, h = 120;
  const Intrinsics K = Intrinsics::FromFov(w, h, 60);
  const double z = 2.0;
  auto coverage = [](double lo, double hi, double u) {  // of [u - 1/2, u + 1/2] by [lo, hi]
    return std::clamp(std::min(hi, u + 0.5) - std::max(lo, u - 0.5), 0.0, 1.0);
  };
  auto frame_at = [&](double delta, render::Frame* f) {
    f->Resize(w, h);
    for (int v = 0; v < h; ++v) {
      for (int u = 0; u < w; ++u) {
        const double x = u - delta;  // the content moves by +delta
        const double c = coverage(40.3, 120.7, x) * coverage(30.6, 90.2, v);
        const double tex =
            90 + 50 * std::sin(0.21 * x + 0.13 * v) + 30 * std::sin(0.05 * x * x / 40 - 0.31 * v);
        const std::size_t k = static_cast<std::size_t>(v) * w + u;
        f->luminance[k] = static_cast<float>(c * tex + (1 - c) * 255.0);
        f->depth[k] = c > 0 ? static_cast<float>(z) : std::numeric_limits<float>::infinity();
      }
    }
  };
  for (const int bins : {16, 32}) {
    for (const double sigma : {1.0, 1.5, 2.0, 3.0}) {
      for (const GradientFilter filter :
           {GradientFilter::kCentral, GradientFilter::kGaussianDerivative}) {
        EntropyOptions o;
        o.bins = bins;
        o.blur_sigma = sigma;
        o.filter = filter;
        EntropyEvaluator ev(o);
        render::Frame f;
        // Instantaneous dE/ddelta: analytic vs central differences (step 1e-3 px) at 40 phases.
        const int n = 40;
        double ss_fd = 0, ss_err = 0, dot = 0, ss_an = 0;
        for (int k = 0; k < n; ++k) {
          const double d = (k + 0.5) / n;
          frame_at(d, &f);
          EntropyResult r;
          ev.Evaluate(f, K, &r);
          // A shift +delta of the content is a camera velocity v_x = -delta z / fx.
          const double an = r.grad6[0] * z / K.fx;
          frame_at(d + 1e-3, &f);
          const double ep = ev.Entropy(f);
          frame_at(d - 1e-3, &f);
          const double fd = (ep - ev.Entropy(f)) / 2e-3;
          ss_fd += fd * fd;
          ss_an += an * an;
          ss_err += (an - fd) * (an - fd);
          dot += an * fd;
        }
        std::printf(
            "bins %2d sigma %.1f %-20s rms dE/ddelta: fd %.5f analytic %.5f error %.5f  cosine "
            "%.3f\n",
            bins, sigma, ToString(filter), std::sqrt(ss_fd / n), std::sqrt(ss_an / n),
            std::sqrt(ss_err / n), dot / std::sqrt(ss_fd * ss_an));
      }
    }
  }
}

// Writes the plane study views as PNGs (to look at them).
void PlaneViews() {
  const Scene plane = Plane();
  const Scene small_plane = Plane(1.6, 1.2);
  const std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane-silhouette", &small_plane,
       Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane2", &plane, Pose5{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)}}};
  for (const StudyView& v : views) {
    render::SplatRenderer renderer;
    render::Frame f;
    renderer.Render(v.scene->cloud, v.scene->spacing, CamFromWorld(v.q, v.scene->frame),
                    v.scene->intrinsics, &f);
    io::WritePng(StudyDir() + "/view_" + v.name + ".png", f.width, f.height, 3, f.rgb.data());
  }
}

// Candidate defaults, with the analytic and finite-difference gradients both averaged over 4
// base poses a fraction of a pixel apart (removes part of the rendering noise from the truth).
void Candidates() {
  const Scene plane = Plane();
  const Scene small_plane = Plane(1.6, 1.2);
  std::vector<StudyView> views = {
      {"plane", &plane, Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane-silhouette", &small_plane,
       Pose5{Eigen::Vector3d(0, 0.1, 0.05), DegToRad(3), DegToRad(2)}},
      {"plane2", &plane, Pose5{Eigen::Vector3d(0.4, -0.2, 0.1), DegToRad(-12), DegToRad(-6)}}};
  Scene lion, cathedral;
  if (const auto dir = SharedDataDir()) {
    lion = LoadScene(*dir + "/statue_lion_takanawa/lion_takanawa.ply");
    views.push_back(
        {"lion", &lion, Pose5{Eigen::Vector3d(-2.9, 0, 0), DegToRad(90), DegToRad(-5)}});
    views.push_back(
        {"lion2", &lion, Pose5{Eigen::Vector3d(-3.6, 0.5, -0.3), DegToRad(75), DegToRad(-10)}});
    cathedral = LoadScene(*dir + "/cathedral_sibenik/sibenik.ply");
    views.push_back(
        {"cathedral", &cathedral, Pose5{Eigen::Vector3d(-17, 0, 1.6), 0.0, DegToRad(5)}});
    views.push_back({"cathedral2", &cathedral,
                     Pose5{Eigen::Vector3d(-8, 1.5, 2.0), DegToRad(30), DegToRad(10)}});
  }
  struct Candidate {
    std::string name;
    int bins;
    SplineOrder spline;
    double blur;
    GradientFilter filter;
    int border = -1;
    int occluder = -1;
  };
  const GradientFilter dog = GradientFilter::kGaussianDerivative;
  const std::vector<Candidate> candidates = {
      {"16/cubic/1.5", 16, SplineOrder::kCubic, 1.5, dog},
      {"16/cubic/2", 16, SplineOrder::kCubic, 2.0, dog},
      {"16/cubic/2/central", 16, SplineOrder::kCubic, 2.0, GradientFilter::kCentral},
      {"16/quadratic/2", 16, SplineOrder::kQuadratic, 2.0, dog},
      {"8/cubic/2", 8, SplineOrder::kCubic, 2.0, dog},
      {"32/cubic/2", 32, SplineOrder::kCubic, 2.0, dog},
      {"32/cubic/1", 32, SplineOrder::kCubic, 1.0, dog},
      {"16/cubic/3", 16, SplineOrder::kCubic, 3.0, dog},
      {"32/cubic/2/border2", 32, SplineOrder::kCubic, 2.0, dog, 2},
      {"32/cubic/2/border0", 32, SplineOrder::kCubic, 2.0, dog, 0},
      {"16/cubic/2/border2", 16, SplineOrder::kCubic, 2.0, dog, 2},
      {"32/cubic/2/occ0", 32, SplineOrder::kCubic, 2.0, dog, 2, 0},
      {"32/cubic/2/occ2", 32, SplineOrder::kCubic, 2.0, dog, 2, 2},
      {"32/cubic/2/occ6", 32, SplineOrder::kCubic, 2.0, dog, 2, 6},
      {"32/quadratic/2", 32, SplineOrder::kQuadratic, 2.0, dog},
      {"64/cubic/2", 64, SplineOrder::kCubic, 2.0, dog}};
  // AUTOTOUR_STUDY_CANDIDATES=",16/cubic/2,32/cubic/2," runs only those.
  const char* only = std::getenv("AUTOTOUR_STUDY_CANDIDATES");
  std::ofstream csv(StudyDir() + "/entropy_candidates.csv");
  csv << "view,candidate,step_px,cosine,scaled_cosine\n";
  for (const StudyView& view : views) {
    for (const Candidate& c : candidates) {
      if (only != nullptr && std::string(only).find("," + c.name + ",") == std::string::npos)
        continue;
      EntropyOptions o;
      o.bins = c.bins;
      o.spline = c.spline;
      o.blur_sigma = c.blur;
      o.filter = c.filter;
      o.border = c.border;
      o.occluder_radius = c.occluder;
      ViewProbe probe(*view.scene, o);
      const double fx = view.scene->intrinsics.fx;
      probe.Analytic(view.q);
      const double z = MedianDepth(probe.frame());
      for (const double px : {2.0, 4.0, 8.0}) {
        const double h_t = px * z / fx, h_r = px / fx;
        Vector5d an = Vector5d::Zero(), fd = Vector5d::Zero();
        for (int j = 0; j < 4; ++j) {
          Vector5d dq;
          dq << 0.3 * (j - 1.5) * z / fx, 0.2 * j * z / fx, 0.0, 0.25 * (j % 2) / fx,
              0.25 * (j / 2) / fx;
          an += probe.Analytic(view.q + dq).grad5;
          fd += probe.FiniteDiffGrad5(view.q + dq, h_t, h_r);
        }
        const double cs = Cosine(an, fd), css = StepScaledCosine(an, fd, h_t, h_r, 3);
        std::printf("%-17s %-20s px %4.1f cos %.3f scaled %.3f\n", view.name.c_str(),
                    c.name.c_str(), px, cs, css);
        csv << view.name << "," << c.name << "," << px << "," << cs << "," << css << "\n";
      }
    }
  }
}

void SixDofSteps() {
  const Scene plane = Plane();
  for (const Pose5& q : {kPlanePose, kPlanePose2}) {
    ViewProbe probe(plane, EntropyOptions{});
    const EntropyResult r = probe.Analytic(q);
    for (const double px : {1.0, 2.0, 3.0, 4.0, 6.0}) {
      const double z = MedianDepth(probe.frame());
      const double h_t = px * z / plane.intrinsics.fx, h_r = px / plane.intrinsics.fx;
      const Vector6d fd = probe.FiniteDiffGrad6(CamFromWorld(q, plane.frame), h_t, h_r);
      std::printf("6 DOF px %.0f: cosine %.4f scaled %.4f  [%s] vs [%s]\n", px, Cosine(r.grad6, fd),
                  StepScaledCosine(r.grad6, fd, h_t, h_r, 3), Format(r.grad6).c_str(),
                  Format(fd).c_str());
    }
  }
}

struct Study {
  const char* name;
  void (*run)();
};
const Study kStudies[] = {{"cosine-against-step-and-settings", CosineAgainstStepAndSettings},
                          {"hessians", Hessians},
                          {"sweeps", Sweeps},
                          {"silhouette-model", SilhouetteModel},
                          {"plane-views", PlaneViews},
                          {"candidates", Candidates},
                          {"six-dof-steps", SixDofSteps}};

}  // namespace
}  // namespace autotour::features

int main(int argc, char** argv) {
  using autotour::features::kStudies;
  if (argc < 2) {
    std::printf("usage: entropy_studies STUDY... | all\nstudies:");
    for (const auto& s : kStudies) std::printf(" %s", s.name);
    std::printf("\n");
    return 2;
  }
  for (int i = 1; i < argc; ++i) {
    bool found = false;
    for (const auto& s : kStudies) {
      if (std::strcmp(argv[i], "all") != 0 && std::strcmp(argv[i], s.name) != 0) continue;
      std::printf("== %s\n", s.name);
      std::fflush(stdout);
      s.run();
      found = true;
    }
    if (!found) {
      std::fprintf(stderr, "entropy_studies: error: unknown study '%s'\n", argv[i]);
      return 2;
    }
  }
  return 0;
}
