// The page of `supergseg view` in headless Chromium (experiments/viewer/tools/probe.mjs drives it)
// against the command line on a short tiny run: every text query (typed into the box, or called
// by script) selects the instance `supergseg query` selects, the highlighted pixels of a
// screenshot at a test view overlap `query --export`'s visible mask (also with the selection
// alone, and none of it with the selection hidden), a `?query=` URL opens with that query drawn,
// the relevance colours are those of the C++ weights, a click picks the SuperG `supergseg click`
// picks (from the pick buffer at a test view, along the ray elsewhere), regrouping at another
// tau_Hier gives GroupSuperGs' parts, and missing or foreign files are reported in the page.
// Skips with a message where node or Chromium cannot start.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/config/config.h"
#include "core/dataset.h"
#include "core/io/file.h"
#include "core/model/superg_set.h"
#include "core/model/superg_weights.h"
#include "core/raster_camera.h"
#include "experiments/pipeline/query.h"
#include "experiments/pipeline/stage2.h"
#include "tests/cli_runner.h"
#include "tests/test_paths.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace sg::testing {
namespace {

class Viewer : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(MakeTempDir("viewer"));
    const fs::path run = *root_ / "run";
    // A tiny scene, trained briefly: the page and the command line must agree on any model.
    for (const std::string& step :
         {"synth --preset tiny --seed 3 --out " + Q(*root_ / "scene"),
          "train --stage 1 --data " + Q(*root_ / "scene") + " --out " + Q(run) +
              " --set stage1.iterations=300",
          "train --stage 2 --out " + Q(run) + " --set stage2.iterations=30",
          "train --stage 3 --out " + Q(run) + " --set stage3.iterations=100",
          "view --run " + Q(run) + " --out " + Q(*root_ / "page")}) {
      const CliResult r = RunCli(step, *root_);
      if (r.exit_code != 0) {
        setup_error_ = new std::string(step + ": " + r.err);
        return;
      }
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }
  void SetUp() override {
    if (setup_error_) FAIL() << *setup_error_;
  }

  // Runs probe.mjs on `page` with `plan`; skips the test when the browser cannot start.
  json Probe(const fs::path& page, const json& plan) {
    static int count = 0;
    const fs::path plan_file = *root_ / ("plan" + std::to_string(++count) + ".json");
    std::ofstream(plan_file) << plan.dump();
    const fs::path probe = SourceDir() / "experiments" / "viewer" / "tools" / "probe.mjs";
    const fs::path out = *root_ / "probe.json", err = *root_ / "probe.err";
    const std::string command = "node --no-warnings --experimental-websocket " + Q(probe) + " " +
                                Q(page) + " " + Q(plan_file) + " >" + Q(out) + " 2>" + Q(err);
    const int status = std::system(command.c_str());
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (code == 3 || code == 9 || code == 127) {  // no browser; node too old (bad option); no node
      skipped_ = "headless Chromium or node cannot start here (" + ReadFileBytes(err) +
                 "); skipping the browser test";
      return {};
    }
    EXPECT_EQ(code, 0) << ReadFileBytes(out) << ReadFileBytes(err);
    return json::parse(ReadFileBytes(out));
  }

  static json QueryJson(const std::string& text, const fs::path& out,
                        const std::string& extra = "") {
    const CliResult r = RunCli(
        "query --run " + Q(*root_ / "run") + " --text " + Q(text) + " --out " + Q(out) + extra,
        *root_);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return json::parse(ReadFileBytes(out / "query.json"));
  }

  static fs::path* root_;
  static std::string* setup_error_;
  std::string skipped_;
};
fs::path* Viewer::root_ = nullptr;
std::string* Viewer::setup_error_ = nullptr;

// data/viewer.js is `SG.manifest(<json>);`.
json ReadManifest(const fs::path& page) {
  const std::string js = ReadFileBytes(page / "data" / "viewer.js");
  const size_t begin = js.find('('), end = js.rfind(')');
  return json::parse(js.substr(begin + 1, end - begin - 1));
}

// The texts of the vocabulary but the relevance negatives: a negative's relevance is at most
// softmax(0) = 0.5 at every SuperG, and which SuperG wins that tie is decided by rounding (the page
// holds the features in float16).
std::vector<std::string> Categories(const json& manifest) {
  std::vector<std::string> texts;
  for (size_t k = 0; k < manifest["vocabulary"].size(); ++k) {
    bool negative = false;
    for (const json& n : manifest["query"]["relevance_negatives"]) negative |= n.get<size_t>() == k;
    if (!negative) texts.push_back(manifest["vocabulary"][k]);
  }
  return texts;
}

#define SKIP_WITHOUT_BROWSER() \
  if (!skipped_.empty()) GTEST_SKIP() << skipped_

TEST_F(Viewer, QueriesSelectWhatTheQueryCommandSelects) {
  const std::vector<std::string> texts = Categories(ReadManifest(*root_ / "page"));
  ASSERT_FALSE(texts.empty());
  const json page =
      Probe(*root_ / "page", {{"queries", texts}, {"typed", texts}, {"export", texts[0]}});
  SKIP_WITHOUT_BROWSER();
  ASSERT_EQ(page.value("state", ""), "ready") << page.dump();
  ASSERT_FALSE(page["queries"].empty());
  std::cout << "first frame at " << page["first_frame_ms"].get<double>() << " ms\n";
  int k = 0;
  for (const json& q : page["queries"]) {
    const std::string text = q["text"];
    const json cli = QueryJson(text, *root_ / ("q" + std::to_string(k++)));
    EXPECT_EQ(q["instance"].get<int>(), cli["instance"].get<int>()) << text;
    EXPECT_EQ(q["superg"].get<int>(), cli["superg"].get<int>()) << text;
    EXPECT_NEAR(q["relevance"].get<double>(), cli["relevance"].get<double>(), 2e-3) << text;
  }
  // Typed into the text box and entered, each text selects what the script call selected.
  ASSERT_EQ(page["typed"].size(), page["queries"].size());
  for (size_t t = 0; t < page["typed"].size(); ++t) {
    EXPECT_EQ(page["typed"][t]["text"], page["queries"][t]["text"]);
    EXPECT_EQ(page["typed"][t]["instance"], page["queries"][t]["instance"]) << t;
    EXPECT_EQ(page["typed"][t]["superg"], page["queries"][t]["superg"]) << t;
  }
  // The page's download holds the Gaussians of `query --export`'s object.ply.
  const fs::path exported = *root_ / "export_first";
  QueryJson(texts[0], *root_ / "q_first", " --export " + Q(exported));
  const std::string ply = ReadFileBytes(exported / "object.ply");
  const size_t at = ply.find("element vertex ") + 15;
  EXPECT_EQ(page["export"]["gaussians"].get<long>(),
            std::stol(ply.substr(at, ply.find('\n', at) - at)));
}

// A screenshot in the colour mode that draws the selection white on black (a pixel's grey level is
// the selection's blend weight), thresholded as the C++ mask is, against `query --export`'s
// visible (or amodal) mask of its view: the highlighted and masked pixel counts and both.
struct Overlap {
  std::string view;
  double highlighted = 0, masked = 0, both = 0, either = 0;
  double iou() const { return either > 0 ? both / either : 1.0; }
};
Overlap HighlightOverlap(const json& manifest, const json& shot, const fs::path& exported,
                         const std::string& kind = "visible") {
  Overlap o;
  const json& view = manifest["views"][shot["view"].get<int>()];
  const int w = view["width"], h = view["height"];
  cv::Mat image = cv::imread(shot["file"].get<std::string>(), cv::IMREAD_GRAYSCALE);
  EXPECT_FALSE(image.empty()) << shot["file"];
  if (image.empty()) return o;
  const json& r = shot["rect"];
  const cv::Rect rect(
      int(std::lround(r["x"].get<double>())), int(std::lround(r["y"].get<double>())),
      int(std::lround(r["width"].get<double>())), int(std::lround(r["height"].get<double>())));
  cv::Mat small;
  cv::resize(image(rect), small, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  const cv::Mat highlighted = small > 255 * manifest["query"]["alpha_threshold"].get<double>();
  o.view = view["name"];
  std::string stem = o.view;
  for (char& c : stem)
    if (c == '/') c = '_';
  const cv::Mat mask = cv::imread((exported / "masks" / (stem + "_" + kind + ".png")).string(),
                                  cv::IMREAD_GRAYSCALE) > 127;
  EXPECT_EQ(mask.size(), highlighted.size()) << stem;
  if (mask.size() != highlighted.size()) return o;
  o.highlighted = cv::countNonZero(highlighted);
  o.masked = cv::countNonZero(mask);
  o.both = cv::countNonZero(mask & highlighted);
  o.either = cv::countNonZero(mask | highlighted);
  return o;
}

// The query whose selection shows most in the test views (a briefly trained model selects small
// pieces for many texts), with its `query --export` folder.
std::string MostVisibleQuery(
    const json& manifest, const fs::path& root, const fs::path& exported,
    const std::function<json(const std::string&, const fs::path&, const std::string&)>& query) {
  std::string text;
  int most = 0, k = 0;
  for (const std::string& t : Categories(manifest)) {
    const json q = query(t, root / ("qe" + std::to_string(k++)), "");
    int visible = 0;
    for (const json& v : q["views"]) visible += v["visible_pixels"].get<int>();
    if (visible > most) most = visible, text = t;
  }
  EXPECT_GE(most, 30) << "no query selects a visible object: the run is too short";
  if (!fs::exists(exported / "masks")) query(text, root / "q_export", " --export " + Q(exported));
  return text;
}

TEST_F(Viewer, HighlightOverlapsTheExportedMask) {
  // Every test view with the selection highlighted; at the first, also the selection alone (then
  // nothing occludes it: the amodal mask) and hidden (none of it white).
  const json manifest = ReadManifest(*root_ / "page");
  const fs::path exported = *root_ / "export";
  const std::string text = MostVisibleQuery(manifest, *root_, exported, QueryJson);
  json shots = json::array();
  auto shot = [&](size_t v, const std::string& show) {
    shots.push_back({{"view", v},
                     {"text", text},
                     {"color", "mask"},
                     {"show", show},
                     {"frames", 6},
                     {"file", (*root_ / ("shot" + std::to_string(v) + show + ".png")).string()}});
  };
  for (size_t v = 0; v < manifest["views"].size(); ++v) shot(v, "all");
  shot(0, "alone");
  shot(0, "hide");
  const json page = Probe(*root_ / "page", {{"screenshots", shots}});
  SKIP_WITHOUT_BROWSER();
  ASSERT_EQ(page.value("state", ""), "ready") << page.dump();
  for (const json& s : page["screenshots"]) {
    const std::string show = s["show"];
    const Overlap o =
        HighlightOverlap(manifest, s, exported, show == "alone" ? "amodal" : "visible");
    std::cout << "\"" << text << "\" at " << o.view << " (" << show << "): IoU " << o.iou()
              << " over " << o.either << " pixels, " << o.highlighted << " highlighted\n";
    if (show == "hide")
      EXPECT_LE(o.highlighted, 0.05 * o.masked) << "the hidden selection still shows at " << o.view;
    else
      EXPECT_GE(o.iou(), 0.8) << text << " at " << o.view << " (" << show << ")";
  }
}

// ?query=...&color=mask opens the page with that query answered and drawn.
TEST_F(Viewer, UrlParametersQueryAndColour) {
  const json manifest = ReadManifest(*root_ / "page");
  const fs::path exported = *root_ / "export";
  const std::string text = MostVisibleQuery(manifest, *root_, exported, QueryJson);
  std::string encoded;
  for (char c : text) encoded += c == ' ' ? std::string("%20") : std::string(1, c);
  const json page = Probe(
      *root_ / "page",
      {{"search", "?query=" + encoded + "&color=mask&view=0"},
       {"screenshots",
        json::array({{{"view", 0}, {"frames", 6}, {"file", (*root_ / "url.png").string()}}})}});
  SKIP_WITHOUT_BROWSER();
  ASSERT_EQ(page.value("state", ""), "ready") << page.dump();
  ASSERT_TRUE(page["url_query"].is_object()) << "the page did not answer ?query=";
  const json cli = QueryJson(text, *root_ / "q_url");
  EXPECT_EQ(page["url_query"]["text"], text);
  EXPECT_EQ(page["url_query"]["instance"].get<int>(), cli["instance"].get<int>());
  const Overlap o = HighlightOverlap(manifest, page["screenshots"][0], exported);
  std::cout << "?query=" << encoded << " at " << o.view << ": IoU " << o.iou() << " over "
            << o.either << " pixels, " << o.highlighted << " highlighted\n";
  EXPECT_GE(o.iou(), 0.8) << page.dump();
}

// The relevance colour mode: each SuperG drawn in the ramp colour of its relevance to the query,
// the rest of the scene dimmed, against the same colours blended by the C++ pixel-to-SuperG
// weights at that view (relevance and selection as `supergseg query` computes them).
cv::Vec3d Ramp(double t) {  // colors.js: dark blue (0) through green to yellow (1)
  t = std::clamp(t, 0.0, 1.0);
  return {std::min(1.0, 2 * t * t), 0.15 + 0.8 * t, 0.5 * (1 - t) + 0.1};
}
TEST_F(Viewer, RelevanceColoursBlendTheQueryCommandsRelevance) {
  const json manifest = ReadManifest(*root_ / "page");
  const std::string text = MostVisibleQuery(manifest, *root_, *root_ / "export", QueryJson);
  const fs::path file = *root_ / "relevance.png";
  const json page = Probe(*root_ / "page", {{"screenshots", json::array({{{"view", 0},
                                                                          {"text", text},
                                                                          {"color", "relevance"},
                                                                          {"show", "all"},
                                                                          {"file", file}}})}});
  SKIP_WITHOUT_BROWSER();
  ASSERT_EQ(page.value("state", ""), "ready") << page.dump();

  const fs::path run = *root_ / "run";
  const Config config = Config::FromFile(run / "config.yaml");
  const Dataset d = LoadDataset(*root_ / "scene", DatasetOptions::FromConfig(config));
  LanguageScene scene;
  LoadLanguageScene(run, &scene);
  const TextFeatures texts = QueryTextFeatures(d, "");
  const Eigen::VectorXf query = texts.embeddings.row(texts.Require(text, "text")).transpose();
  const QueryOptions options = QueryOptions::FromConfig(config);
  const std::vector<float> relevance = Relevance(
      scene.language, query, RelevanceNegatives(texts, config), options.relevance_temperature);
  const TextSelection selection = SelectByRelevance(scene, relevance, options.selection);
  const SuperGSet& g = scene.run.superg;
  // Per SuperG its colour in 0-255 as the page sets it: the ramp, and the unselected dimmed.
  std::vector<cv::Vec3d> colour(g.num_superg);
  for (int j = 0; j < g.num_superg; ++j) {
    colour[j] = Ramp(relevance[j]) * 255.0;
    for (int c = 0; c < 3; ++c) colour[j][c] = std::round(colour[j][c]);
    if (g.instance_of_superg[j] != selection.instance)
      colour[j] = colour[j] * 0.3 + cv::Vec3d::all(40);
  }
  const json& view = manifest["views"][0];
  const View& v = d.views[view["index"].get<int>()];
  const SuperGWeights w =
      RenderSuperGWeights(scene.run.stage1, AnchorAssociation::Hard(g.superg_of_anchor),
                          g.num_superg, ToRasterCamera(v.camera, v.pose));
  const cv::Vec3d background(d.background.x() * 255, d.background.y() * 255,
                             d.background.z() * 255);
  cv::Mat expected(w.height, w.width, CV_64FC3,
                   cv::Scalar(background[0], background[1], background[2]));
  for (int r = 0; r < w.rows(); ++r) {
    cv::Vec3d sum(0, 0, 0);
    double alpha = 0;
    for (uint32_t e = w.offsets[r]; e < w.offsets[r + 1]; ++e) {
      sum += colour[w.superg[e]] * w.weight[e];
      alpha += w.weight[e];
    }
    expected.at<cv::Vec3d>(w.pixels[r] / w.width, w.pixels[r] % w.width) =
        sum + background * (1 - alpha);
  }
  // The screenshot at the view's size (RGB: OpenCV reads BGR).
  const json& shot = page["screenshots"][0];
  const json& rect = shot["rect"];
  cv::Mat image = cv::imread(file.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << file;
  cv::Mat small, actual;
  cv::resize(image(cv::Rect(int(std::lround(rect["x"].get<double>())),
                            int(std::lround(rect["y"].get<double>())),
                            int(std::lround(rect["width"].get<double>())),
                            int(std::lround(rect["height"].get<double>())))),
             small, cv::Size(w.width, w.height), 0, 0, cv::INTER_AREA);
  cv::cvtColor(small, small, cv::COLOR_BGR2RGB);
  small.convertTo(actual, CV_64FC3);
  const cv::Scalar error = cv::mean(cv::abs(actual - expected));
  std::cout << "\"" << text << "\" in relevance colours at " << view["name"].get<std::string>()
            << ": mean |page - C++| per channel " << error[0] << ", " << error[1] << ", "
            << error[2] << " (of 255)\n";
  for (int c = 0; c < 3; ++c) EXPECT_LT(error[c], 8.0) << "channel " << c;
}

// `supergseg click` at a view's pixel: its click.json, or null where nothing is drawn.
json CliClick(const fs::path& root, int view, int x, int y, const fs::path& out) {
  const std::string pixel = std::to_string(x) + "," + std::to_string(y);
  const CliResult r = RunCli("click --run " + Q(root / "run") + " --view " + std::to_string(view) +
                                 " --pixel " + pixel + " --level instance --out " + Q(out),
                             root);
  if (r.exit_code != 0) {
    EXPECT_NE(r.err.find("no Gaussian is drawn"), std::string::npos) << pixel << r.err;
    return nullptr;
  }
  return json::parse(ReadFileBytes(out / "click.json"));
}

TEST_F(Viewer, ClicksPickTheSuperGOfTheClickCommand) {
  const json manifest = ReadManifest(*root_ / "page");
  const json& view = manifest["views"][0];
  const int w = view["width"], h = view["height"];
  json clicks = json::array();
  for (const auto& [fx, fy] : {std::pair{0.5, 0.5}, {0.3, 0.6}, {0.7, 0.4}, {0.5, 0.8}})
    clicks.push_back({{"view", 0}, {"x", int(fx * w)}, {"y", int(fy * h)}, {"level", "instance"}});
  const json page = Probe(*root_ / "page", {{"clicks", clicks}});
  SKIP_WITHOUT_BROWSER();
  ASSERT_EQ(page.value("state", ""), "ready") << page.dump();
  int k = 0;
  for (const json& c : page["clicks"]) {
    EXPECT_EQ(c["how"].get<std::string>().rfind("pick buffer", 0), 0u) << c.dump();
    const json cli =
        CliClick(*root_, view["index"], c["x"], c["y"], *root_ / ("click" + std::to_string(k++)));
    if (cli.is_null()) {  // nothing drawn there: the page must say so too
      EXPECT_EQ(c["superg"].get<int>(), -1) << c.dump();
      continue;
    }
    EXPECT_EQ(c["superg"].get<int>(), cli["superg"].get<int>()) << c.dump();
    EXPECT_EQ(c["instance"].get<int>(), cli["instance"].get<int>()) << c.dump();
  }
}

// Away from the test views' cameras a click blends the PLY's Gaussians along the pixel's ray. With
// the camera left at a test view as if orbited there, that blend gives the instance `supergseg
// click` gives at most pixels (the PLY holds the Gaussians decoded at one view, so elsewhere it
// approximates the rasterizer); a click after a real orbit takes the same path.
TEST_F(Viewer, ClicksAwayFromThePresetsBlendAlongTheRay) {
  const json manifest = ReadManifest(*root_ / "page");
  const int k = manifest["views"].size() > 1 ? 1 : 0;
  const json& view = manifest["views"][k];
  const int w = view["width"], h = view["height"];
  json clicks = json::array();
  for (double fy : {0.3, 0.5, 0.7})
    for (double fx : {0.2, 0.4, 0.6, 0.8})
      clicks.push_back({{"view", k}, {"x", int(fx * w)}, {"y", int(fy * h)}, {"free", true}});
  clicks.push_back({{"view", k}, {"x", w / 2}, {"y", h / 2}, {"orbit", {60, 20}}});
  const json page = Probe(*root_ / "page", {{"clicks", clicks}});
  SKIP_WITHOUT_BROWSER();
  ASSERT_EQ(page.value("state", ""), "ready") << page.dump();
  ASSERT_EQ(page["clicks"].size(), clicks.size());
  int drawn = 0, same = 0, n = 0;
  for (const json& c : page["clicks"]) {
    EXPECT_EQ(c["how"], "blend along the ray") << c.dump();
    if (c.contains("orbit")) continue;
    const json cli = CliClick(*root_, view["index"], c["x"], c["y"],
                              *root_ / ("ray_click" + std::to_string(n++)));
    if (cli.is_null()) continue;
    ++drawn;
    same += c["instance"].get<int>() == cli["instance"].get<int>();
  }
  std::cout << "clicks along the ray at " << view["name"].get<std::string>() << ": " << same
            << " of " << drawn << " drawn pixels in the instance of supergseg click\n";
  ASSERT_GT(drawn, 0);
  EXPECT_GE(same, 0.75 * drawn);
}

TEST_F(Viewer, RegroupingGivesTheGroupingOfTheRun) {
  SuperGRun run;
  LoadSuperGRun(*root_ / "run", &run);
  const Config config = Config::FromFile(*root_ / "run" / "config.yaml");
  const GroupingOptions options = GroupingOptions::FromConfig(config);
  const std::vector<double> taus = {options.tau_hier, 0.6, 0.97};
  const json page = Probe(*root_ / "page", {{"regroup", taus}});
  SKIP_WITHOUT_BROWSER();
  ASSERT_EQ(page.value("state", ""), "ready") << page.dump();
  for (size_t k = 0; k < taus.size(); ++k) {
    GroupingOptions o = options;
    o.tau_hier = taus[k];
    SuperGSet g = run.superg;
    GroupSuperGs(&g, o);
    EXPECT_EQ(page["regroup"][k]["part"].get<std::vector<int>>(), g.part_of_superg) << taus[k];
    EXPECT_EQ(page["regroup"][k]["parts"].get<int>(), g.num_parts) << taus[k];
  }
}

TEST_F(Viewer, ReportsMissingAndForeignFilesInThePage) {
  const fs::path broken = *root_ / "broken";
  fs::copy(*root_ / "page", broken, fs::copy_options::recursive);
  fs::remove(broken / "data" / "superg_part.js");
  json page = Probe(broken, json::object());
  SKIP_WITHOUT_BROWSER();
  EXPECT_EQ(page.value("state", ""), "error");
  EXPECT_NE(page.value("error", "").find("data/superg_part.js is missing"), std::string::npos)
      << page.dump();
  // A data file of another page (another run id).
  std::string other = ReadFileBytes(*root_ / "page" / "data" / "superg_part.js");
  const size_t at = other.find("\"run\":\"") + 7;
  other.replace(at, 8, "00000000");
  WriteFileAtomic(broken / "data" / "superg_part.js", other);
  page = Probe(broken, json::object());
  EXPECT_NE(page.value("error", "").find("belongs to another page"), std::string::npos)
      << page.dump();
  fs::remove(broken / "viewer.bundle.js");
  page = Probe(broken, json::object());
  EXPECT_NE(page.value("error", "").find("viewer.bundle.js is missing"), std::string::npos)
      << page.dump();
}

TEST_F(Viewer, ARunWithoutStage3ShowsTheSceneWithQueriesDisabled) {
  const fs::path run = *root_ / "run_no_stage3";
  fs::create_directories(run / "checkpoints");
  for (const char* f : {"config.yaml", "checkpoints/stage1.ckpt", "checkpoints/stage2.ckpt"})
    fs::copy_file(*root_ / "run" / f, run / f);
  const CliResult r =
      RunCli("view --run " + Q(run) + " --out " + Q(*root_ / "page_no_stage3"), *root_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("queries disabled"), std::string::npos) << r.out;
  const json page = Probe(*root_ / "page_no_stage3", json::object());
  SKIP_WITHOUT_BROWSER();
  EXPECT_EQ(page.value("state", ""), "ready") << page.dump();
  EXPECT_FALSE(page["manifest"]["queries"].get<bool>());
  EXPECT_NE(page["manifest"]["queries_disabled"].get<std::string>().find("stage-3"),
            std::string::npos);
}

}  // namespace
}  // namespace sg::testing
