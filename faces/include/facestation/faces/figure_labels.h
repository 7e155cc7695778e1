// Labels on the pictures the station writes for people: a grid of rendered tiles with a title (the
// subject's pseudonym, never a numeric id), a name per row and per column, a caption per tile, and a
// colour bar with its scale for heat maps. Text is drawn with OpenCV's Hershey font, so a figure reads
// without its figures.json beside it.
#pragma once

#include <string>
#include <vector>

#include "facestation/core/range_image.h"

namespace facestation::faces {

struct GridLabels {
    std::string title;                  // one line above the grid; empty: no title band
    std::vector<std::string> rows;      // drawn left of each row ('\n' splits lines); empty: no margin
    std::vector<std::string> columns;   // drawn above each column; empty: no header band
    std::vector<std::string> captions;  // one per tile, drawn in its top-left corner; empty: none
};

// Where the parts of a labelled grid lie (pixels), so that a reader (or a test) can find them.
struct GridLayout {
    int title_height = 0;     // the title band: rows [0, title_height)
    int header_height = 0;    // the column names: rows [title_height, title_height + header_height)
    int row_label_width = 0;  // the row names: columns [0, row_label_width)
    int gap = 0;
    int tile_width = 0, tile_height = 0, columns = 0, rows = 0;
    int labels = 0;           // text items drawn (title, row and column names, captions)
    // Top-left pixel of tile i.
    int tile_x(int i) const { return row_label_width + gap + (i % columns) * (tile_width + gap); }
    int tile_y(int i) const { return title_height + header_height + gap + (i / columns) * (tile_height + gap); }
};

struct LabelledGrid {
    ColourImage image;
    GridLayout layout;
};

// The tiles (all one size) in rows of `columns`, on white, with their labels. Throws
// Error(kInvalidArgument) for no tiles, columns < 1, tiles of different sizes, or more row, column or
// caption names than there are rows, columns or tiles.
LabelledGrid labelled_grid(const std::vector<ColourImage>& tiles, int columns, const GridLabels& labels, int gap_px = 4);

// A vertical colour bar of processing::colour_map's Turbo map from `lo` (bottom, blue) to `hi` (top,
// red), with `ticks` (>= 2) values labelled in `unit`, appended on the right of `image`; the bar runs
// over the image's rows [top, image.height - 8). Throws Error(kInvalidArgument) unless hi > lo.
struct ColourBar {
    double lo = 0.0, hi = 1.0;
    std::string unit = "mm";
    int ticks = 5;
    int top = 8;  // first row of the bar (below a title band, say)
};
struct BarLayout {
    int x = 0, width = 0;      // the bar's columns [x, x + width)
    int y_top = 0, y_bottom = 0;  // its rows [y_top, y_bottom): hi at y_top, lo at y_bottom - 1
};
ColourImage with_colour_bar(const ColourImage& image, const ColourBar& bar, BarLayout* layout = nullptr);

// Draws one line of dark text with its baseline-left corner at (x, y); `scale` 0.5 is about 12 px tall.
void draw_label(ColourImage& image, const std::string& text, int x, int y, double scale = 0.5);

}  // namespace facestation::faces
