// The one model of the Markdown pages the project writes (stage summaries, evaluation results,
// the demo summary, run reports, ablation tables): a list of blocks (headings, paragraphs, tables,
// images), rendered as Markdown, or as one self-contained HTML page with the images embedded.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace sg {

class Document {
 public:
  using Row = std::vector<std::string>;

  explicit Document(std::string title) : title_(std::move(title)) {}

  Document& Heading(std::string text);    // a section ("## ")
  Document& Text(std::string paragraph);  // `code` spans are the only inline markup
  Document& Table(Row header, std::vector<Row> rows);
  // Images by path relative to the page's folder, each with its caption.
  Document& Images(std::vector<std::pair<std::filesystem::path, std::string>> images);
  Document& List(std::vector<std::string> items);  // a bulleted list
  // Verbatim lines (e.g. a command's printout), as a fenced block.
  Document& Preformatted(std::string text);

  const std::string& title() const { return title_; }
  std::string ToMarkdown() const;
  // The images are read from `folder` and embedded as data URLs.
  std::string ToHtml(const std::filesystem::path& folder) const;

 private:
  struct Block {
    enum Kind { kHeading, kText, kTable, kImages, kPreformatted, kList } kind;
    std::string text;
    std::vector<Row> rows;  // table: header first; list: one item per row
    std::vector<std::pair<std::filesystem::path, std::string>> images;
  };
  std::string title_;
  std::vector<Block> blocks_;
};

// A Markdown table (header row, separator, rows), as Document writes its tables.
std::string MarkdownTable(const Document::Row& header, const std::vector<Document::Row>& rows);

// A score with `decimals` digits, or "n/a" when it is negative (the metrics' mark for "none").
std::string Score(double value, int decimals = 3);
// A number with `decimals` fixed digits.
std::string Fixed(double value, int decimals);

// Standard Base64 (RFC 4648, with padding), for bytes embedded in HTML and scripts.
std::string Base64(const std::string& bytes);

}  // namespace sg
