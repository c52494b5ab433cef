#pragma once
//! \file Text and picture furniture for the QC pictures: titles, view names, L/R markers,
//! legends and colour bars. The font is DejaVu Sans rasterised once into the source
//! (tools/make-font), so the text is the same bytes on every machine and needs no font
//! library or font file at run time.
#include <string>
#include <vector>

#include "brainmatch/core/colour.h"
#include "brainmatch/core/png.h"
#include "brainmatch/render/render.h"

namespace brainmatch::render {

enum class Font {
  kSmall,  //!< DejaVu Sans, 13 px: labels, legends, markers
  kLarge,  //!< DejaVu Sans Bold, 17 px: titles
};

//! Height of one line of `font` in pixels (ascent + descent).
int line_height(Font font);

//! Width in pixels of UTF-8 `text` (characters the font lacks count as '?').
int text_width(const std::string& text, Font font);

//! Draws UTF-8 `text` with the top of its line at (x, y), its coverage blended over the
//! picture in `colour`; clipped to the picture.
void draw_text(RgbImage& image, int x, int y, const std::string& text, Rgb colour, Font font = Font::kSmall);

//! Draws UTF-8 `text` turned a quarter turn anticlockwise (reading upwards): it starts at y
//! and runs towards the top, the top of its line at column x (axis labels of columns).
void draw_text_up(RgbImage& image, int x, int y, const std::string& text, Rgb colour,
                  Font font = Font::kSmall);

//! A filled rectangle, clipped to the picture.
void fill_rect(RgbImage& image, int x, int y, int width, int height, Rgb colour);

//! A label drawn on a box of `background` with a 3 px margin, its top-left at (x, y) (L/R
//! markers over slices and surfaces).
void draw_tag(RgbImage& image, int x, int y, const std::string& text, Rgb colour, Rgb background,
              Font font = Font::kSmall);

//! One swatch and its text in a legend.
struct LegendEntry {
  Rgb colour;
  std::string text;
};

//! The picture with a white band on top holding `title` (large) and `subtitle` (small, may be
//! empty), and below it, when not empty, a band of legend swatches wrapped to the width.
RgbImage with_header(const RgbImage& picture, const std::string& title, const std::string& subtitle,
                     const std::vector<LegendEntry>& legend = {});

//! Pictures side by side, top-aligned, each with `names[i]` centred above it (an empty name
//! draws none); shorter ones padded with `background`, `gap` pixels between them.
RgbImage labelled_row(const std::vector<RgbImage>& pictures, const std::vector<std::string>& names,
                      Rgb background = {255, 255, 255}, int gap = 0);

//! A render_views() picture (`views` side by side, each `view_width` pixels wide) with a band
//! naming each view above it and orientation markers at its sides: A/P on the lateral views,
//! L/R on the others (where the patient's left and right are on that view).
RgbImage with_view_names(const RgbImage& picture, const std::vector<View>& views, int view_width);

}  // namespace brainmatch::render
