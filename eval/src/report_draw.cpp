#include "report_draw.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>

#include "hcm/report/canvas.hpp"

namespace hcm::eval {
namespace fs = std::filesystem;
using nlohmann::json;
using report::Canvas;
using report::Rgb;
namespace colors = report::colors;

namespace {

std::optional<Eigen::Vector2d> Project(const geometry::CameraIntrinsics& K, const Eigen::Vector3d& p) {
  if (p.z() <= 1e-6) return std::nullopt;
  return Eigen::Vector2d(K.fx * p.x() / p.z() + K.cx, K.fy * p.y() / p.z() + K.cy);
}

Canvas DrawScene(const SceneDrawing& s) {
  Canvas c(s.width, s.height + 14, colors::kBlack);
  float lo = 1e9f, hi = 0.0f;
  for (float d : s.depth)
    if (d > 0) lo = std::min(lo, d), hi = std::max(hi, d);
  const float span = std::max(hi - lo, 1e-3f);
  for (int v = 0; v < s.height; ++v)
    for (int u = 0; u < s.width; ++u) {
      const float d = s.depth[static_cast<std::size_t>(v) * s.width + u];
      const auto g = d > 0 ? static_cast<std::uint8_t>(235 - 190 * (d - lo) / span) : std::uint8_t{0};
      c.Set(u, v + 14, {g, g, g});
    }
  c.Text(2, 3, s.title, colors::kWhite);
  for (const auto& p : s.poses) {
    const Rgb col = p.kind == DrawnPose::kCorrect ? colors::kGreen
                    : p.kind == DrawnPose::kWrong ? colors::kRed
                                                  : colors::kYellow;
    // Outline: silhouette edges (one adjacent face toward the camera, the other away) and creases (faces
    // toward the camera meeting at more than 30°).
    const auto& m = *p.mesh;
    std::map<std::pair<int, int>, std::vector<int>> edges;
    for (std::size_t f = 0; f < m.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const int a = m.faces()[f][k], b = m.faces()[f][(k + 1) % 3];
        edges[{std::min(a, b), std::max(a, b)}].push_back(static_cast<int>(f));
      }
    auto front = [&](int f) { return (p.X_CM.linear() * m.FaceNormal(f)).dot(p.X_CM * m.Corner(f, 0)) < 0; };
    for (const auto& [e, faces] : edges) {
      bool draw = false;
      if (faces.size() == 1) {
        draw = front(faces[0]);
      } else {
        const bool f0 = front(faces[0]), f1 = front(faces[1]);
        draw = f0 != f1 || (f0 && m.FaceNormal(faces[0]).dot(m.FaceNormal(faces[1])) < std::cos(M_PI / 6));
      }
      if (!draw) continue;
      const auto pa = Project(s.K, p.X_CM * m.vertices()[e.first]),
                 pb = Project(s.K, p.X_CM * m.vertices()[e.second]);
      if (pa && pb) c.Line(pa->x(), pa->y() + 14, pb->x(), pb->y() + 14, col);
    }
    if (p.X_CG) {
      const auto o = Project(s.K, p.X_CG->translation());
      const auto t = Project(s.K, p.X_CG->translation() - 0.04 * p.X_CG->linear().col(2));
      if (o && t) {
        c.Line(o->x(), o->y() + 14, t->x(), t->y() + 14, colors::kBlue, 2);
        c.Circle(o->x(), o->y() + 14, 3, colors::kBlue, true);
      }
    }
  }
  return c;
}

void Axes(Canvas& c, int x0, int y0, int x1, int y1, const std::string& title, const std::string& xlabel) {
  c.Line(x0, y1, x1, y1, colors::kBlack);
  c.Line(x0, y0, x0, y1, colors::kBlack);
  c.Text(x0, 6, title, colors::kBlack, 2);
  c.Text((x0 + x1) / 2 - Canvas::TextWidth(xlabel) / 2, y1 + 22, xlabel, colors::kBlack);
}

std::string Fmt(double v, int digits = 3) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

std::string Num(const json& v, int digits = 3) {
  return v.is_number() ? Fmt(v.get<double>(), digits) : "n/a";
}

}  // namespace

std::string WriteReport(const fs::path& dir, const json& r, const std::vector<SceneDrawing>& scenes,
                        const std::vector<std::pair<double, double>>& rvv,
                        const std::vector<double>& runtime_ms) {
  fs::create_directories(dir);
  std::vector<std::string> scene_files;
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    const std::string f = "scene_" + std::to_string(i) + ".png";
    DrawScene(scenes[i]).WritePng((dir / f).string());
    scene_files.push_back(f);
  }
  {  // recall against visibility
    Canvas c(640, 320);
    const int x0 = 50, x1 = 620, y0 = 40, y1 = 280;
    Axes(c, x0, y0, x1, y1, "RECALL VS VISIBLE FRACTION", "visible fraction (bins of 0.1)");
    for (int b = 0; b < 10; ++b) {
      const double w = (x1 - x0) / 10.0;
      const int bx = x0 + static_cast<int>(b * w) + 4, ex = x0 + static_cast<int>((b + 1) * w) - 4;
      const double rec = rvv[b].second;
      if (rvv[b].first > 0) c.FillRect(bx, y1 - static_cast<int>(rec * (y1 - y0)), ex, y1 - 1, colors::kBlue);
      c.Text(bx, y1 + 6, Fmt(b / 10.0, 1), colors::kBlack);
      c.Text(bx, y1 - static_cast<int>(rec * (y1 - y0)) - 18, rvv[b].first > 0 ? Fmt(rec, 2) : "-",
             colors::kBlack);
      c.Text(bx, y1 - static_cast<int>(rec * (y1 - y0)) - 9,
             "N" + std::to_string(static_cast<int>(rvv[b].first)), colors::kGrey);
    }
    c.Text(4, y0, "1.0", colors::kBlack);
    c.Text(4, y1 - 8, "0.0", colors::kBlack);
    c.WritePng((dir / "recall_vs_visibility.png").string());
  }
  {  // runtime histogram
    Canvas c(640, 320);
    const int x0 = 50, x1 = 620, y0 = 40, y1 = 280;
    Axes(c, x0, y0, x1, y1, "RUNTIME PER BIN IMAGE", "ms (work detection, wall)");
    const double hi =
        runtime_ms.empty() ? 1.0 : std::max(1.0, *std::max_element(runtime_ms.begin(), runtime_ms.end()));
    constexpr int kBins = 20;
    std::vector<int> h(kBins, 0);
    for (double v : runtime_ms) ++h[std::min(kBins - 1, static_cast<int>(v / hi * kBins))];
    const int top = std::max(1, *std::max_element(h.begin(), h.end()));
    for (int b = 0; b < kBins; ++b) {
      const double w = (x1 - x0) / static_cast<double>(kBins);
      c.FillRect(x0 + static_cast<int>(b * w) + 2, y1 - h[b] * (y1 - y0) / top,
                 x0 + static_cast<int>((b + 1) * w) - 2, y1 - 1, colors::kOrange);
    }
    for (int b = 0; b <= kBins; b += 5)
      c.Text(x0 + b * (x1 - x0) / kBins - 6, y1 + 6, Fmt(hi * b / kBins, 0), colors::kBlack);
    c.Text(4, y0, std::to_string(top), colors::kBlack);
    c.WritePng((dir / "runtime_histogram.png").string());
  }

  const json& d = r["detection"];
  const json& g = r["grasp"];
  const json& q = r["discharge"];
  const json& t = r["runtime_ms"];
  std::ostringstream md;
  md << "# hcm eval: " << r["dataset"].get<std::string>() << " / " << r["split"].get<std::string>() << "\n\n"
     << r["scenes"] << " scenes (" << r["bin_images"] << " bin images, " << r["discharge_images"]
     << " discharge images); detections from " << r["source"].get<std::string>() << ".\n\n"
     << "## Detection (true positive: symmetry-aware MSSD < 0.1·diameter)\n\n"
     << "| precision | recall | recall (visib ≥ 0.5) | F1 | AP | median MSSD mm | AR_MSSD | AR_MSPD | AR_VSD "
        "|\n"
     << "|---|---|---|---|---|---|---|---|---|\n"
     << "| " << Num(d["precision"]) << " | " << Num(d["recall"]) << " | " << Num(d["recall_visib_ge_0.5"])
     << " | " << Num(d["f1"]) << " | " << Num(d["ap"]) << " | " << Num(d["median_mssd_mm"]) << " | "
     << Num(d["ar_mssd"]) << " | " << Num(d["ar_mspd"]) << " | " << Num(d["ar_vsd"]) << " |\n\n"
     << "Recall at ADD-S < 0.1·d " << Num(d["recall_adds_0.1d"]) << ", MSSD < 5 mm "
     << Num(d["recall_mssd_5mm"]) << ", < 10 mm " << Num(d["recall_mssd_10mm"])
     << "; rotation error median/p90 " << Num(d["rotation_error_deg"]["median"], 2) << "/"
     << Num(d["rotation_error_deg"]["p90"], 2) << " deg, translation "
     << Num(d["translation_error_mm"]["median"], 2) << "/" << Num(d["translation_error_mm"]["p90"], 2)
     << " mm. " << d["targets"] << " targets, " << d["tp"] << " TP, " << d["fp"] << " FP.\n\n";
  for (const char* key : {"by_class", "by_clutter", "by_visibility"}) {
    if (!d.contains(key)) continue;
    md << "| " << key << " | targets | TP | recall | precision |\n|---|---|---|---|---|\n";
    for (const auto& [k, v] : d[key].items())
      md << "| " << k << " | " << v["targets"] << " | " << v["tp"] << " | " << Num(v["recall"]) << " | "
         << (v.contains("precision") ? Num(v["precision"]) : "") << " |\n";
    md << "\n";
  }
  md << "![recall vs visibility](recall_vs_visibility.png)\n\n"
     << "## Grasp\n\nTop-1 success " << Num(g["top1_success"]) << " (" << g["top1_successes"] << " of "
     << g["top1_images"] << " images with a feasible ground-truth grasp); transfer error median/p90 "
     << Num(g["transfer_error_mm"]["median"], 2) << "/" << Num(g["transfer_error_mm"]["p90"], 2)
     << " mm; offered grasps clear of the true scene " << Num(g["collision_free_fraction"])
     << "; Spearman(graspability, success) " << Num(g["spearman_graspability_success"]) << ".\n\n"
     << "## Discharge\n\nSuccess " << Num(q["success"]) << " over " << q["images"] << " trays ("
     << q["images_with_a_valid_place"] << " with a valid place, " << q["placed_correctly"]
     << " placed correctly, " << q["correct_refusals"] << " correct refusals); ECE " << Num(q["ece"])
     << ".\n\n"
     << "## Runtime\n\nWork detection per bin image: p50 " << Num(t["p50"], 1) << " ms, p95 "
     << Num(t["p95"], 1) << " ms, max " << Num(t["max"], 1) << " ms.\n\n";
  if (t.contains("stages")) {
    md << "| stage | p50 ms | p95 ms |\n|---|---|---|\n";
    for (const auto& [k, v] : t["stages"].items())
      md << "| " << k << " | " << Num(v["p50"], 1) << " | " << Num(v["p95"], 1) << " |\n";
    md << "\n";
  }
  md << "![runtime histogram](runtime_histogram.png)\n\n## Scenes\n\nGreen: correct pose; red: false "
        "detection; "
        "yellow: missed ground truth; blue: the offered grasp (TCP and approach).\n\n";
  for (std::size_t i = 0; i < scene_files.size(); ++i)
    md << "![" << scenes[i].title << "](" << scene_files[i] << ")\n\n";
  std::ofstream(dir / "report.md") << md.str();
  return md.str();
}

}  // namespace hcm::eval
