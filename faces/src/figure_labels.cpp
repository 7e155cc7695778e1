// Titles, row and column names, captions and colour bars drawn on the station's figures (see
// figure_labels.h).
#include "facestation/faces/figure_labels.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "facestation/core/error.h"
#include "facestation/processing/mesh_render.h"

namespace facestation::faces {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kScale = 0.5;
constexpr int kLineHeight = 16;   // pixels per text line at kScale
constexpr int kTitleHeight = 28;  // the title band
constexpr int kPad = 6;

[[noreturn]] void invalid(const std::string& message) { throw_error(ErrorCode::kInvalidArgument, message); }

cv::Mat wrap(ColourImage& image) { return {image.height, image.width, CV_8UC3, image.rgb.data()}; }

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> out;
    std::stringstream in(text);
    for (std::string line; std::getline(in, line);) out.push_back(line);
    return out;
}

int text_width(const std::string& text, double scale = kScale) {
    int baseline = 0;
    int w = 0;
    for (const auto& line : lines_of(text)) w = std::max(w, cv::getTextSize(line, kFont, scale, 1, &baseline).width);
    return w;
}

ColourImage blank(int width, int height) {
    ColourImage out;
    out.width = width;
    out.height = height;
    out.rgb.assign(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3, 255);
    return out;
}

void blit(const ColourImage& from, ColourImage& to, int x0, int y0) {
    for (int r = 0; r < from.height; ++r)
        std::copy_n(from.rgb.begin() + static_cast<std::ptrdiff_t>(r) * from.width * 3, from.width * 3,
                    to.rgb.begin() + (static_cast<std::ptrdiff_t>(y0 + r) * to.width + x0) * 3);
}

// A tick's value: as few digits as the scale needs.
std::string tick_text(double v, double step) {
    char buf[32];
    const int digits = step >= 1.0 ? 0 : step >= 0.1 ? 1 : 2;
    std::snprintf(buf, sizeof buf, "%.*f", digits, v);
    return buf;
}

}  // namespace

void draw_label(ColourImage& image, const std::string& text, int x, int y, double scale) {
    cv::Mat m = wrap(image);
    int line = 0;
    for (const auto& l : lines_of(text))
        cv::putText(m, l, cv::Point(x, y + line++ * kLineHeight), kFont, scale, cv::Scalar(25, 25, 25), 1, cv::LINE_AA);
}

LabelledGrid labelled_grid(const std::vector<ColourImage>& tiles, int columns, const GridLabels& labels, int gap_px) {
    if (tiles.empty() || columns < 1) invalid("a labelled grid needs tiles and at least one column");
    if (gap_px < 0) invalid("a labelled grid's gap must not be negative");
    const int tw = tiles.front().width, th = tiles.front().height;
    for (const auto& t : tiles)
        if (t.width != tw || t.height != th) invalid("grid tiles differ in size");
    GridLayout L;
    L.gap = gap_px;
    L.tile_width = tw;
    L.tile_height = th;
    L.columns = std::min<int>(columns, static_cast<int>(tiles.size()));
    L.rows = (static_cast<int>(tiles.size()) + columns - 1) / columns;
    if (static_cast<int>(labels.rows.size()) > L.rows) invalid("a labelled grid has more row names than rows");
    if (static_cast<int>(labels.columns.size()) > L.columns) invalid("a labelled grid has more column names than columns");
    if (labels.captions.size() > tiles.size()) invalid("a labelled grid has more captions than tiles");
    L.title_height = labels.title.empty() ? 0 : kTitleHeight;
    L.header_height = labels.columns.empty() ? 0 : kLineHeight + kPad;
    int row_w = 0;
    for (const auto& r : labels.rows) row_w = std::max(row_w, text_width(r));
    L.row_label_width = labels.rows.empty() ? 0 : row_w + 2 * kPad;
    const int grid_w = L.columns * tw + (L.columns + 1) * gap_px;
    const int width = std::max(L.row_label_width + grid_w, labels.title.empty() ? 0 : text_width(labels.title) + 2 * kPad);
    ColourImage out = blank(width, L.title_height + L.header_height + L.rows * th + (L.rows + 1) * gap_px);
    for (std::size_t i = 0; i < tiles.size(); ++i) blit(tiles[i], out, L.tile_x(static_cast<int>(i)), L.tile_y(static_cast<int>(i)));
    if (!labels.title.empty()) {
        draw_label(out, labels.title, kPad, kTitleHeight - 9, 0.6);
        ++L.labels;
    }
    for (std::size_t c = 0; c < labels.columns.size(); ++c) {
        const int x = L.tile_x(static_cast<int>(c)) + (tw - text_width(labels.columns[c])) / 2;
        draw_label(out, labels.columns[c], std::max(0, x), L.title_height + kLineHeight);
        ++L.labels;
    }
    for (std::size_t r = 0; r < labels.rows.size(); ++r) {
        const int n = static_cast<int>(lines_of(labels.rows[r]).size());
        const int y = L.tile_y(static_cast<int>(r) * columns) + th / 2 - (n * kLineHeight) / 2 + kLineHeight - 4;
        draw_label(out, labels.rows[r], kPad, y);
        ++L.labels;
    }
    for (std::size_t i = 0; i < labels.captions.size(); ++i) {
        if (labels.captions[i].empty()) continue;
        draw_label(out, labels.captions[i], L.tile_x(static_cast<int>(i)) + kPad, L.tile_y(static_cast<int>(i)) + kLineHeight);
        ++L.labels;
    }
    return {std::move(out), L};
}

ColourImage with_colour_bar(const ColourImage& image, const ColourBar& bar, BarLayout* layout) {
    if (!(bar.hi > bar.lo)) invalid("a colour bar needs hi above lo");
    if (bar.ticks < 2) invalid("a colour bar needs at least two ticks");
    constexpr int kBarWidth = 18;
    char top_text[64];
    std::snprintf(top_text, sizeof top_text, "%.1f %s", bar.hi, bar.unit.c_str());
    const int label_w = std::max(text_width(top_text), text_width(bar.unit)) + 2 * kPad;
    ColourImage out = blank(image.width + kPad + kBarWidth + label_w, image.height);
    blit(image, out, 0, 0);
    BarLayout b;
    b.x = image.width + kPad;
    b.width = kBarWidth;
    b.y_top = std::clamp(bar.top + kLineHeight + 8, 0, image.height - 2);  // room for the unit above the top tick
    b.y_bottom = std::max(b.y_top + 2, image.height - 8);
    const int h = b.y_bottom - b.y_top;
    Eigen::VectorXd values(h);
    for (int r = 0; r < h; ++r) values(r) = bar.hi - (bar.hi - bar.lo) * r / static_cast<double>(h - 1);
    const Colours c = processing::colour_map(values, bar.lo, bar.hi);
    for (int r = 0; r < h; ++r)
        for (int x = b.x; x < b.x + kBarWidth; ++x)
            for (int k = 0; k < 3; ++k)
                out.rgb[(static_cast<std::size_t>(b.y_top + r) * static_cast<std::size_t>(out.width) + static_cast<std::size_t>(x)) * 3 +
                        static_cast<std::size_t>(k)] = c(r, k);
    cv::Mat m = wrap(out);
    cv::rectangle(m, cv::Point(b.x - 1, b.y_top - 1), cv::Point(b.x + kBarWidth, b.y_bottom), cv::Scalar(25, 25, 25), 1);
    draw_label(out, bar.unit, b.x, b.y_top - 9);
    const double step = (bar.hi - bar.lo) / (bar.ticks - 1);
    for (int t = 0; t < bar.ticks; ++t) {
        const double v = bar.lo + step * t;
        const int y = b.y_bottom - 1 - static_cast<int>(std::lround((v - bar.lo) / (bar.hi - bar.lo) * (h - 1)));
        cv::line(m, cv::Point(b.x + kBarWidth, y), cv::Point(b.x + kBarWidth + 4, y), cv::Scalar(25, 25, 25), 1);
        draw_label(out, tick_text(v, step), b.x + kBarWidth + 7, y + 5);
    }
    if (layout) *layout = b;
    return out;
}

}  // namespace facestation::faces
