#include "experiments/pipeline/run_report.h"

#include <algorithm>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/io/file.h"
#include "core/io/json_file.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

// The report as blocks, rendered once as Markdown and once as HTML.
struct Block {
  enum Kind { kHeading, kText, kTable, kImages } kind;
  std::string text;                                      // heading or paragraph
  std::vector<std::vector<std::string>> rows;            // table: header first
  std::vector<std::pair<fs::path, std::string>> images;  // relative path, caption
};

std::string Base64(const std::string& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t v = static_cast<uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<uint8_t>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) v |= static_cast<uint8_t>(bytes[i + 2]);
    out += table[(v >> 18) & 63];
    out += table[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? table[v & 63] : '=';
  }
  return out;
}

std::string Html(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else if (c == '"')
      out += "&quot;";
    else
      out += c;
  }
  return out;
}

std::string Fixed(double v, int decimals) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << v;
  return o.str();
}

nlohmann::json Metrics(const fs::path& file) {
  return fs::exists(file) ? ReadJsonFile(file) : nlohmann::json();
}

std::string Number(const nlohmann::json& j, const char* key, double scale, int decimals) {
  return j.contains(key) && j[key].is_number() ? Fixed(j[key].get<double>() * scale, decimals)
                                               : "–";
}

// The first `n` PNGs of a folder, by name.
std::vector<fs::path> Pngs(const fs::path& run, const fs::path& folder, size_t n,
                           const std::string& contains = "") {
  std::vector<fs::path> out;
  if (!fs::is_directory(run / folder)) return out;
  for (const fs::directory_entry& e : fs::directory_iterator(run / folder))
    if (e.path().extension() == ".png" &&
        e.path().filename().string().find(contains) != std::string::npos)
      out.push_back(folder / e.path().filename());
  std::sort(out.begin(), out.end());
  if (out.size() > n) out.resize(n);
  return out;
}

Block Images(const std::vector<fs::path>& paths) {
  Block b{Block::kImages, "", {}, {}};
  for (const fs::path& p : paths) b.images.emplace_back(p, p.stem().string());
  return b;
}

std::string ToMarkdown(const std::vector<Block>& blocks) {
  std::ostringstream md;
  for (const Block& b : blocks) {
    switch (b.kind) {
      case Block::kHeading:
        md << (b.text.rfind("Run report", 0) == 0 ? "# " : "## ") << b.text << "\n\n";
        break;
      case Block::kText:
        md << b.text << "\n\n";
        break;
      case Block::kTable:
        for (size_t r = 0; r < b.rows.size(); ++r) {
          md << "|";
          for (const std::string& c : b.rows[r]) md << " " << c << " |";
          md << "\n";
          if (r == 0) {
            md << "|";
            for (size_t c = 0; c < b.rows[r].size(); ++c) md << "---|";
            md << "\n";
          }
        }
        md << "\n";
        break;
      case Block::kImages:
        for (const auto& [path, caption] : b.images)
          md << "![" << caption << "](" << path.string() << ")\n";
        md << "\n";
        break;
    }
  }
  return md.str();
}

std::string ToHtml(const std::vector<Block>& blocks, const fs::path& run) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" << Html(blocks.front().text)
    << "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
       "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px "
       "8px;text-align:right}"
       "td:first-child,th:first-child{text-align:left}figure{display:inline-block;margin:4px}"
       "img{image-rendering:pixelated;max-width:100%}figcaption{font-size:small;color:#666}</"
       "style></head><body>\n";
  for (const Block& b : blocks) {
    switch (b.kind) {
      case Block::kHeading:
        h << (b.text.rfind("Run report", 0) == 0 ? "<h1>" : "<h2>") << Html(b.text)
          << (b.text.rfind("Run report", 0) == 0 ? "</h1>\n" : "</h2>\n");
        break;
      case Block::kText: {
        // Inline `code` spans are the only Markdown the texts use.
        std::string t = Html(b.text), out;
        bool code = false;
        for (char c : t) {
          if (c == '`') {
            out += code ? "</code>" : "<code>";
            code = !code;
          } else {
            out += c;
          }
        }
        h << "<p>" << out << "</p>\n";
        break;
      }
      case Block::kTable:
        h << "<table>\n";
        for (size_t r = 0; r < b.rows.size(); ++r) {
          h << "<tr>";
          for (const std::string& c : b.rows[r])
            h << (r == 0 ? "<th>" : "<td>") << Html(c) << (r == 0 ? "</th>" : "</td>");
          h << "</tr>\n";
        }
        h << "</table>\n";
        break;
      case Block::kImages:
        h << "<div>";
        for (const auto& [path, caption] : b.images)
          h << "<figure><img src=\"data:image/png;base64," << Base64(ReadFileBytes(run / path))
            << "\"><figcaption>" << Html(caption) << "</figcaption></figure>";
        h << "</div>\n";
        break;
    }
  }
  h << "</body></html>\n";
  return h.str();
}

}  // namespace

int WriteRunReport(const fs::path& run, const RunReportOptions& options) {
  if (!fs::is_directory(run / "checkpoints") && !fs::is_directory(run / "stage1"))
    throw Error(run, "not a run folder (no checkpoints/ or stage1/)");
  const nlohmann::json s1 = Metrics(run / "stage1" / "metrics.json"),
                       s2 = Metrics(run / "stage2" / "metrics.json"),
                       s3 = Metrics(run / "stage3" / "metrics.json"),
                       lerf = Metrics(run / "eval" / "lerf-ovs" / "metrics.json"),
                       semantic = Metrics(run / "eval" / "semantic" / "metrics.json");
  const size_t n = static_cast<size_t>(std::max(options.views, 1));
  std::vector<Block> blocks;
  blocks.push_back({Block::kHeading,
                    "Run report: " + fs::absolute(run).lexically_normal().filename().string(),
                    {},
                    {}});
  blocks.push_back({Block::kText,
                    "Everything below is read from the run folder (each stage's `metrics.json` and "
                    "previews, and the "
                    "evaluations); the Markdown version is `report.md`.",
                    {},
                    {}});

  std::vector<std::vector<std::string>> headline{{"stage", "result"}};
  if (!s1.is_null())
    headline.push_back(
        {"1: neural Gaussians + feature fields",
         Number(s1, "anchors", 1, 0) + " anchors, test PSNR " + Number(s1, "mean_psnr", 1, 2) +
             " dB, instance ARI " + Number(s1, "mean_instance_ari", 1, 3) + ", part ARI " +
             Number(s1, "mean_part_ari", 1, 3) + ", " + Number(s1, "train_seconds", 1, 0) + " s"});
  if (!s2.is_null())
    headline.push_back({"2: SuperGs (" + s2.value("clustering", std::string("?")) + ")",
                        Number(s2, "superg", 1, 0) + " SuperGs, " + Number(s2, "instances", 1, 0) +
                            " instances, " + Number(s2, "parts", 1, 0) + " parts; purity " +
                            Number(s2, "purity", 1, 4) + ", instance ARI " +
                            Number(s2, "instance_ari", 1, 3) + ", " + Number(s2, "seconds", 1, 0) +
                            " s"});
  if (!s3.is_null())
    headline.push_back({"3: language field (" + s3.value("method", std::string("?")) + ")",
                        "mean 1 - cos " + Number(s3, "loss", 1, 4) + " over " +
                            Number(s3, "views", 1, 0) + " views, " + Number(s3, "seconds", 1, 1) +
                            " s"});
  if (!lerf.is_null())
    headline.push_back({"3D selection (LERF-OVS)",
                        "mIoU " + Number(lerf, "miou", 100, 2) + ", mAcc@0.25 " +
                            Number(lerf, "macc", 100, 2) + ", " +
                            Number(lerf, "seconds_per_query", 1000, 1) + " ms per query"});
  if (!semantic.is_null())
    headline.push_back({"2D semantic segmentation", "mIoU " + Number(semantic, "miou", 100, 2) +
                                                        ", mAcc " +
                                                        Number(semantic, "macc", 100, 2)});
  if (lerf.contains("amodal"))
    for (const nlohmann::json& a : lerf["amodal"])
      headline.push_back({"partly hidden " + a.value("category", std::string("object")),
                          "amodal IoU " + Number(a, "amodal_iou", 100, 2) + ", visible-only " +
                              Number(a, "visible_only_iou", 100, 2)});
  blocks.push_back({Block::kHeading, "Results", {}, {}});
  blocks.push_back({Block::kTable, "", headline, {}});

  struct Section {
    const char* title;
    const char* text;
    fs::path folder;
    std::string contains;
  };
  const std::vector<Section> sections = {
      {"Stage 1: renders and feature fields",
       "Each row: render, image, instance features, hierarchical features "
       "(PCA colours).",
       "stage1/previews", ""},
      {"Stage 2: SuperGs, instances and parts",
       "Each row: image, SuperGs, instances, parts (distinct colours).", "stage2/previews", ""},
      {"Stage 3: language field",
       "Image and the SuperG language features (first three principal components).",
       "stage3/previews", ""},
  };
  int shown = 0;
  for (const Section& s : sections) {
    const std::vector<fs::path> images = Pngs(run, s.folder, n, s.contains);
    if (images.empty()) continue;
    blocks.push_back({Block::kHeading, s.title, {}, {}});
    blocks.push_back({Block::kText, s.text, {}, {}});
    blocks.push_back(Images(images));
    shown += static_cast<int>(images.size());
  }
  // Query overlays: every query at the first test view that has them.
  const std::vector<fs::path> first = Pngs(run, "eval/lerf-ovs/overlays", 1);
  if (!first.empty()) {
    const std::string stem = first[0].stem().string();
    const std::string frame = stem.substr(0, stem.find('_', stem.find('_') + 1));  // frame_00004
    const std::vector<fs::path> overlays = Pngs(run, "eval/lerf-ovs/overlays", 64, frame + "_");
    blocks.push_back({Block::kHeading, "Text queries (3D selection)", {}, {}});
    blocks.push_back({Block::kText,
                      "At " + frame + ": green the ground truth, red the selection rendered alone.",
                      {},
                      {}});
    blocks.push_back(Images(overlays));
    shown += static_cast<int>(overlays.size());
  }
  for (const auto& [j, title, score] :
       {std::tuple{&lerf, "Per query (3D selection)", "mAcc@0.25"},
        std::tuple{&semantic, "Per class (semantic segmentation)", "recall"}}) {
    if (j->is_null() || !j->contains("classes")) continue;
    std::vector<std::vector<std::string>> rows{{"name", "frames", "IoU", score}};
    for (const nlohmann::json& c : (*j)["classes"])
      rows.push_back({c.value("name", std::string()), Number(c, "frames", 1, 0),
                      Number(c, "iou", 100, 2), Number(c, "accuracy", 100, 2)});
    blocks.push_back({Block::kHeading, title, {}, {}});
    blocks.push_back({Block::kTable, "", rows, {}});
  }
  const std::vector<fs::path> semantic_maps = Pngs(run, "eval/semantic/overlays", n);
  if (!semantic_maps.empty()) {
    blocks.push_back({Block::kText, "Semantic maps at test views:", {}, {}});
    blocks.push_back(Images(semantic_maps));
    shown += static_cast<int>(semantic_maps.size());
  }
  WriteFileAtomic(run / "report.md", ToMarkdown(blocks));
  WriteFileAtomic(run / "report.html", ToHtml(blocks, run));
  return shown;
}

}  // namespace sg
