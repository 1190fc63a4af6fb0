#include "hmd/core/html_page.hpp"

#include <algorithm>
#include <cstdint>

#include "hmd/core/error.hpp"
#include "hmd/core/output.hpp"

namespace hmd::core {

std::string base64(const std::string& bytes) {
  static constexpr char kDigits[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::size_t n = std::min<std::size_t>(3, bytes.size() - i);
    std::uint32_t word = 0;
    for (std::size_t k = 0; k < 3; ++k)
      word = (word << 8) | (k < n ? static_cast<unsigned char>(bytes[i + k]) : 0u);
    for (std::size_t k = 0; k < 4; ++k) out += k <= n ? kDigits[(word >> (18 - 6 * k)) & 63u] : '=';
  }
  return out;
}

std::string html_escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

HtmlPage::HtmlPage(std::string title) : title_(std::move(title)) {}

void HtmlPage::heading(const std::string& text, int level) {
  const std::string tag = "h" + std::to_string(std::clamp(level, 1, 4));
  body_ += "<" + tag + ">" + html_escape(text) + "</" + tag + ">\n";
}

void HtmlPage::paragraph(const std::string& text) {
  body_ += "<p>" + html_escape(text) + "</p>\n";
}

void HtmlPage::table(const std::vector<std::string>& header,
                     const std::vector<std::vector<std::string>>& rows) {
  body_ += "<table>\n<tr>";
  for (const std::string& h : header) body_ += "<th>" + html_escape(h) + "</th>";
  body_ += "</tr>\n";
  for (const std::vector<std::string>& row : rows) {
    body_ += "<tr>";
    for (const std::string& cell : row)
      body_ += (cell == "pass" ? "<td class=\"pass\">" : cell == "FAIL" ? "<td class=\"fail\">" : "<td>") +
               html_escape(cell) + "</td>";
    body_ += "</tr>\n";
  }
  body_ += "</table>\n";
}

void HtmlPage::images(const std::vector<std::pair<std::string, std::string>>& png_and_caption, int width_px) {
  body_ += "<div class=\"row\">\n";
  for (const auto& [path, caption] : png_and_caption) {
    const std::string bytes = core::read_file(path);
    if (bytes.size() < 8 || bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0)
      throw InputError(path + ": not a PNG image (the report inlines PNGs only)");
    body_ += "<figure style=\"max-width:" + std::to_string(width_px) + "px\"><img class=\"zoom\" src=\"data:image/png;base64," +
             base64(bytes) + "\" alt=\"" + html_escape(caption) + "\" title=\"click: full size\"><figcaption>" +
             html_escape(caption) + "</figcaption></figure>\n";
  }
  body_ += "</div>\n";
}

void HtmlPage::figure(const std::string& svg, const std::string& caption) {
  body_ += "<figure class=\"plot\">" + svg + "<figcaption>" + html_escape(caption) + "</figcaption></figure>\n";
}

std::string HtmlPage::html() const {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" +
         html_escape(title_) +
         "</title>\n<style>\nbody{font-family:sans-serif;max-width:1400px;margin:1em auto;padding:0 1em}\n"
         "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 8px;"
         "text-align:right}th{background:#eee}td:first-child{text-align:left}\n"
         "td.pass{background:#d9f2d9}td.fail{background:#f8d0d0;font-weight:bold}\n"
         ".row{display:flex;flex-wrap:wrap;gap:12px}figure{margin:0 0 0.8em 0}img{width:100%;image-rendering:pixelated}"
         "img.zoom{cursor:zoom-in}figcaption{font-size:small}figure.plot svg{max-width:100%;height:auto}\n"
         "#full{display:none;position:fixed;inset:0;background:rgba(0,0,0,0.85);overflow:auto;cursor:zoom-out;"
         "z-index:9}#full img{width:auto;max-width:none;margin:1em}\n</style>\n</head>\n<body>\n<h1>" +
         html_escape(title_) + "</h1>\n" + body_ +
         "<div id=\"full\"><img alt=\"the image at full size\"></div>\n<script>\n"
         "(function(){var failed=[];window.addEventListener('error',function(e){failed.push('script: '+e.message);});\n"
         "var full=document.getElementById('full');\n"
         "document.querySelectorAll('img.zoom').forEach(function(img){img.addEventListener('click',function(){"
         "full.firstChild.src=img.src;full.style.display='block';});});\n"
         "full.addEventListener('click',function(){full.style.display='none';});\n"
         "window.addEventListener('load',function(){document.querySelectorAll('img.zoom').forEach(function(img){"
         "if(!img.complete||img.naturalWidth===0)failed.push('image: '+img.alt);});\n"
         "document.body.setAttribute('data-self-check',failed.length?failed.join('; '):'ok');});})();\n"
         "</script>\n</body>\n</html>\n";
}

}  // namespace hmd::core
