// Text from the built-in font (font_data.inc, made by tools/make-font), and the header,
// legend and label bands of the QC pictures.
#include "brainmatch/render/text.h"

#include <algorithm>
#include <cstdint>

namespace brainmatch::render {

namespace {

struct Glyph {
  int code, advance, x, y, w, h, offset;  // offset into the coverage string
};

struct GlyphTable {
  int ascent, descent;
  std::vector<Glyph> glyphs;
  const char* coverage;  // one hex digit (0-15) a pixel, rows of w digits
};

#include "font_data.inc"

const GlyphTable& table(Font f) { return f == Font::kLarge ? kLargeFont : kSmallFont; }

// The code points of UTF-8 `s`; a malformed byte is '?'.
std::vector<int> code_points(const std::string& s) {
  std::vector<int> out;
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    int n = c < 0x80 ? 0 : (c >> 5) == 6 ? 1 : (c >> 4) == 14 ? 2 : (c >> 3) == 30 ? 3 : -1;
    if (n < 0 || i + n >= s.size() + (n == 0 ? 1 : 0)) {
      out.push_back('?');
      ++i;
      continue;
    }
    int cp = n == 0 ? c : c & (0x3f >> n);
    bool ok = true;
    for (int k = 1; k <= n; ++k) {
      if (i + k >= s.size()) {
        ok = false;
        break;
      }
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d >> 6) != 2) ok = false;
      cp = (cp << 6) | (d & 0x3f);
    }
    out.push_back(ok ? cp : '?');
    i += ok ? n + 1 : 1;
  }
  return out;
}

const Glyph& glyph(const GlyphTable& t, int cp) {
  for (const auto& g : t.glyphs)
    if (g.code == cp) return g;
  for (const auto& g : t.glyphs)
    if (g.code == '?') return g;
  return t.glyphs.front();
}

int hex(char c) { return c <= '9' ? c - '0' : c - 'a' + 10; }

void blend(RgbImage& img, int x, int y, Rgb c, int coverage15) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height || coverage15 == 0) return;
  std::uint8_t* p = &img.pixels[(static_cast<std::size_t>(y) * img.width + x) * 3];
  const Rgb mixed = lerp(Rgb{p[0], p[1], p[2]}, c, coverage15 / 15.0);
  p[0] = mixed.r;
  p[1] = mixed.g;
  p[2] = mixed.b;
}

}  // namespace

int line_height(Font font) { return table(font).ascent + table(font).descent; }

int text_width(const std::string& text, Font font) {
  int w = 0;
  for (int cp : code_points(text)) w += glyph(table(font), cp).advance;
  return w;
}

// Calls put(along, across, coverage) for every pixel of the text: `along` from the start of
// the line, `across` from its top.
template <typename Put>
void each_pixel(const std::string& text, Font font, Put put) {
  const GlyphTable& t = table(font);
  int x = 0;
  for (int cp : code_points(text)) {
    const Glyph& g = glyph(t, cp);
    for (int r = 0; r < g.h; ++r)
      for (int c = 0; c < g.w; ++c) put(x + g.x + c, g.y + r, hex(t.coverage[g.offset + r * g.w + c]));
    x += g.advance;
  }
}

void draw_text(RgbImage& image, int x, int y, const std::string& text, Rgb colour, Font font) {
  each_pixel(text, font,
             [&](int along, int across, int c) { blend(image, x + along, y + across, colour, c); });
}

void draw_text_up(RgbImage& image, int x, int y, const std::string& text, Rgb colour, Font font) {
  each_pixel(text, font,
             [&](int along, int across, int c) { blend(image, x + across, y - along, colour, c); });
}

void fill_rect(RgbImage& image, int x, int y, int width, int height, Rgb colour) {
  for (int yy = std::max(0, y); yy < std::min(image.height, y + height); ++yy)
    for (int xx = std::max(0, x); xx < std::min(image.width, x + width); ++xx)
      image.set(xx, yy, colour.r, colour.g, colour.b);
}

void draw_tag(RgbImage& image, int x, int y, const std::string& text, Rgb colour, Rgb background, Font font) {
  fill_rect(image, x, y, text_width(text, font) + 6, line_height(font) + 2, background);
  draw_text(image, x + 3, y + 1, text, colour, font);
}

RgbImage with_header(const RgbImage& picture, const std::string& title, const std::string& subtitle,
                     const std::vector<LegendEntry>& legend) {
  const int pad = 6, swatch = 12, big = line_height(Font::kLarge), small = line_height(Font::kSmall);
  const int width = std::max(
      picture.width, 2 * pad + std::max(text_width(title, Font::kLarge), text_width(subtitle, Font::kSmall)));
  // Legend entries laid out left to right, wrapped at the width.
  std::vector<std::pair<int, int>> at;  // per entry: x, row
  int x = pad, rows = legend.empty() ? 0 : 1;
  for (const auto& e : legend) {
    const int w = swatch + 4 + text_width(e.text, Font::kSmall) + 14;
    if (x + w > width - pad && x > pad) {
      x = pad;
      ++rows;
    }
    at.emplace_back(x, rows - 1);
    x += w;
  }
  const int header = pad + big + (subtitle.empty() ? 0 : small) + rows * (small + 2) + pad;
  RgbImage out(width, header + picture.height);
  std::fill(out.pixels.begin(), out.pixels.end(), std::uint8_t{255});
  draw_text(out, pad, pad, title, Rgb{20, 20, 20}, Font::kLarge);
  if (!subtitle.empty()) draw_text(out, pad, pad + big, subtitle, Rgb{70, 70, 70}, Font::kSmall);
  const int legend_y = pad + big + (subtitle.empty() ? 0 : small);
  for (std::size_t i = 0; i < legend.size(); ++i) {
    const int lx = at[i].first, ly = legend_y + at[i].second * (small + 2);
    fill_rect(out, lx, ly + (small - swatch) / 2, swatch, swatch, Rgb{60, 60, 60});
    fill_rect(out, lx + 1, ly + (small - swatch) / 2 + 1, swatch - 2, swatch - 2, legend[i].colour);
    draw_text(out, lx + swatch + 4, ly, legend[i].text, Rgb{40, 40, 40}, Font::kSmall);
  }
  for (int y = 0; y < picture.height; ++y)
    std::copy_n(&picture.pixels[static_cast<std::size_t>(y) * picture.width * 3], picture.width * 3,
                &out.pixels[(static_cast<std::size_t>(header + y) * width) * 3]);
  return out;
}

RgbImage labelled_row(const std::vector<RgbImage>& pictures, const std::vector<std::string>& names,
                      Rgb background, int gap) {
  const int band = line_height(Font::kSmall) + 4;
  int width = 0, height = 0;
  for (std::size_t i = 0; i < pictures.size(); ++i) {
    width += pictures[i].width + (i > 0 ? gap : 0);
    height = std::max(height, pictures[i].height);
  }
  RgbImage out(width, band + height);
  fill_rect(out, 0, 0, width, band + height, background);
  const Rgb ink =
      (background.r + background.g + background.b) / 3 > 127 ? Rgb{40, 40, 40} : Rgb{235, 235, 235};
  int x = 0;
  for (std::size_t i = 0; i < pictures.size(); ++i) {
    const RgbImage& p = pictures[i];
    const std::string& name = i < names.size() ? names[i] : std::string();
    if (!name.empty()) draw_text(out, x + (p.width - text_width(name, Font::kSmall)) / 2, 2, name, ink);
    for (int y = 0; y < p.height; ++y)
      std::copy_n(&p.pixels[static_cast<std::size_t>(y) * p.width * 3], p.width * 3,
                  &out.pixels[(static_cast<std::size_t>(band + y) * width + x) * 3]);
    x += p.width + gap;
  }
  return out;
}

RgbImage with_view_names(const RgbImage& picture, const std::vector<View>& views, int view_width) {
  const int band = line_height(Font::kSmall) + 4;
  RgbImage out(picture.width, picture.height + band);
  std::fill(out.pixels.begin(), out.pixels.end(), std::uint8_t{255});
  std::copy(picture.pixels.begin(), picture.pixels.end(),
            out.pixels.begin() + static_cast<std::ptrdiff_t>(band) * out.width * 3);
  const Rgb ink{40, 40, 40}, tag_ink{255, 255, 255}, tag_box{60, 60, 60};
  for (std::size_t i = 0; i < views.size(); ++i) {
    const int x0 = static_cast<int>(i) * view_width;
    const std::string name = std::string("from the ") + view_name(views[i]);
    draw_text(out, x0 + (view_width - text_width(name, Font::kSmall)) / 2, 2, name, ink);
    // What lies at the picture's left and right edge of this view.
    const char* sides[6][2] = {{"A", "P"}, {"P", "A"}, {"L", "R"}, {"R", "L"}, {"R", "L"}, {"L", "R"}};
    const auto* s = sides[static_cast<int>(views[i])];
    const int y = band + picture.height / 2 - line_height(Font::kSmall) / 2;
    draw_tag(out, x0 + 4, y, s[0], tag_ink, tag_box);
    draw_tag(out, x0 + view_width - text_width(s[1], Font::kSmall) - 10, y, s[1], tag_ink, tag_box);
  }
  return out;
}

}  // namespace brainmatch::render
