#include "experiments/pipeline/document.h"

#include <cstdint>
#include <iomanip>
#include <sstream>

#include "core/io/file.h"

namespace fs = std::filesystem;

namespace sg {
namespace {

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

// Inline `code` spans as <code>.
std::string HtmlWithCode(const std::string& text) {
  std::string out;
  bool code = false;
  for (char c : Html(text)) {
    if (c == '`') {
      out += code ? "</code>" : "<code>";
      code = !code;
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace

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

Document& Document::Heading(std::string text) {
  blocks_.push_back({Block::kHeading, std::move(text), {}, {}});
  return *this;
}

Document& Document::Text(std::string paragraph) {
  blocks_.push_back({Block::kText, std::move(paragraph), {}, {}});
  return *this;
}

Document& Document::Table(Row header, std::vector<Row> rows) {
  rows.insert(rows.begin(), std::move(header));
  blocks_.push_back({Block::kTable, "", std::move(rows), {}});
  return *this;
}

Document& Document::Images(std::vector<std::pair<fs::path, std::string>> images) {
  blocks_.push_back({Block::kImages, "", {}, std::move(images)});
  return *this;
}

Document& Document::List(std::vector<std::string> items) {
  Block b{Block::kList, "", {}, {}};
  for (std::string& item : items) b.rows.push_back({std::move(item)});
  blocks_.push_back(std::move(b));
  return *this;
}

Document& Document::Preformatted(std::string text) {
  blocks_.push_back({Block::kPreformatted, std::move(text), {}, {}});
  return *this;
}

std::string Document::ToMarkdown() const {
  std::ostringstream md;
  md << "# " << title_ << "\n\n";
  for (const Block& b : blocks_) {
    switch (b.kind) {
      case Block::kHeading:
        md << "## " << b.text << "\n\n";
        break;
      case Block::kText:
        md << b.text << "\n\n";
        break;
      case Block::kTable:
        md << MarkdownTable(b.rows[0], {b.rows.begin() + 1, b.rows.end()}) << "\n";
        break;
      case Block::kImages:
        for (const auto& [path, caption] : b.images)
          md << "![" << caption << "](" << path.string() << ")\n";
        md << "\n";
        break;
      case Block::kList:
        for (const Row& item : b.rows) md << "- " << item[0] << "\n";
        md << "\n";
        break;
      case Block::kPreformatted:
        md << "```\n"
           << b.text << (b.text.empty() || b.text.back() == '\n' ? "" : "\n") << "```\n\n";
        break;
    }
  }
  return md.str();
}

std::string Document::ToHtml(const fs::path& folder) const {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" << Html(title_)
    << "</title>\n<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
       "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px "
       "8px;text-align:right}"
       "td:first-child,th:first-child{text-align:left}figure{display:inline-block;margin:4px}"
       "img{image-rendering:pixelated;max-width:100%}figcaption{font-size:small;color:#666}</"
       "style></head><body>\n<h1>"
    << Html(title_) << "</h1>\n";
  for (const Block& b : blocks_) {
    switch (b.kind) {
      case Block::kHeading:
        h << "<h2>" << Html(b.text) << "</h2>\n";
        break;
      case Block::kText:
        h << "<p>" << HtmlWithCode(b.text) << "</p>\n";
        break;
      case Block::kTable:
        h << "<table>\n";
        for (size_t r = 0; r < b.rows.size(); ++r) {
          h << "<tr>";
          for (const std::string& c : b.rows[r])
            h << (r == 0 ? "<th>" : "<td>") << HtmlWithCode(c) << (r == 0 ? "</th>" : "</td>");
          h << "</tr>\n";
        }
        h << "</table>\n";
        break;
      case Block::kImages:
        h << "<div>";
        for (const auto& [path, caption] : b.images)
          h << "<figure><img src=\"data:image/png;base64," << Base64(ReadFileBytes(folder / path))
            << "\"><figcaption>" << Html(caption) << "</figcaption></figure>";
        h << "</div>\n";
        break;
      case Block::kList:
        h << "<ul>";
        for (const Row& item : b.rows) h << "<li>" << HtmlWithCode(item[0]) << "</li>";
        h << "</ul>\n";
        break;
      case Block::kPreformatted:
        h << "<pre>" << Html(b.text) << "</pre>\n";
        break;
    }
  }
  h << "</body></html>\n";
  return h.str();
}

std::string MarkdownTable(const Document::Row& header, const std::vector<Document::Row>& rows) {
  std::ostringstream md;
  auto row = [&](const Document::Row& cells) {
    md << "|";
    for (const std::string& c : cells) md << " " << c << " |";
    md << "\n";
  };
  row(header);
  md << "|";
  for (size_t c = 0; c < header.size(); ++c) md << "---|";
  md << "\n";
  for (const Document::Row& r : rows) row(r);
  return md.str();
}

std::string Fixed(double value, int decimals) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << value;
  return o.str();
}

std::string Score(double value, int decimals) { return value < 0 ? "n/a" : Fixed(value, decimals); }

}  // namespace sg
