// Boundary refinement of a thresholded mask by each edge pixel's object fraction (see brace/bg_model.hpp).
//
// The decisions are defined on the whole image: the band, the reference classes and the windows are
// clipped to the image only. They are computed inside a few disjoint rectangles instead, one per group
// of nearby mask pixels (the bounding box of the group grown by `pad`, everything a decision looks
// at): no mask pixel outside a rectangle is within `pad` of it, so a rectangle's morphology, classes
// and window sums equal the whole image's. The objects on the table are far apart, so the rectangles
// cover a small part of the image. Each window sum is the sum of its columns' sums, and a column's sum
// slides down one row with two pixel updates while the band stays near that column. The sums are
// integers and the decision is the same double arithmetic, operation for operation, as the direct
// per-pixel form (the SSE2 paths only move the same values; BRACE_REFINE_GENERIC builds without them).
#include <algorithm>
#include <array>
#include <climits>
#include <cstdint>
#include <cstring>
#include <type_traits>
#include <vector>

#include "brace/bg_model.hpp"

#if defined(__SSE2__) && !defined(BRACE_REFINE_GENERIC)
#include <emmintrin.h>
#define BRACE_REFINE_SSE2 1
#endif

namespace brace::vision {
namespace {

// Pixel classes of the reference map.
constexpr std::uint8_t kNone = 0, kObject = 1, kBackground = 2;

// A group of mask pixels: their bounding box (inclusive) and the rectangle it needs, grown and clipped.
struct Box {
    int x0 = INT_MAX, y0 = INT_MAX, x1 = INT_MIN, y1 = INT_MIN;
    bool empty() const { return x0 > x1; }
    void add(const Box &b) {
        x0 = std::min(x0, b.x0), y0 = std::min(y0, b.y0), x1 = std::max(x1, b.x1), y1 = std::max(y1, b.y1);
    }
    Box grown(int pad, int cols, int rows) const {
        return {std::max(0, x0 - pad), std::max(0, y0 - pad), std::min(cols - 1, x1 + pad),
                std::min(rows - 1, y1 + pad)};
    }
    bool overlaps(const Box &b) const { return x0 <= b.x1 && b.x0 <= x1 && y0 <= b.y1 && b.y0 <= y1; }
};

// Sums over a window column or a window, {object count, B, G, R, background count, B, G, R}, as
// one vector: 16-bit lanes (arithmetic modulo 2^16) when every window sum is below 2^16, that is
// (2 window + 1)^2 255 < 65536, else 32-bit lanes. Prefix sums wrap in 16 bits; their differences,
// the window sums, are exact.
using Sum16 = std::uint16_t __attribute__((vector_size(16)));
using Sum32 = std::int32_t __attribute__((vector_size(32)));
constexpr int kMaxWindow16 = 7;

template <class V>
struct Sums {
    std::vector<V> col, prefix, win; // column sums, their prefix sums along a run, a row's window sums
};

// Buffers reused across calls (one set per thread).
struct Workspace {
    std::vector<Box> tiles, groups;
    std::vector<std::uint8_t> nz, tmp, grown, shrunk, deep, near, band, cls, ones;
    std::vector<const std::uint8_t *> rows; // the rectangle's image rows, from its left edge
    std::vector<int> col_row;               // the row whose window a column sum holds, INT_MIN: none
    Sums<Sum16> s16;
    Sums<Sum32> s32;
    std::vector<int> px; // one row's band pixels
};

constexpr int kTileCols = 64, kTileRows = 8;

// Whether any of the n bytes at p (n <= kTileCols) is nonzero.
bool any_nonzero(const std::uint8_t *p, int n) {
    if (n == kTileCols) {
#ifdef BRACE_REFINE_SSE2
        __m128i any = _mm_loadu_si128(reinterpret_cast<const __m128i *>(p));
        for (int i = 16; i < kTileCols; i += 16)
            any = _mm_or_si128(any, _mm_loadu_si128(reinterpret_cast<const __m128i *>(p + i)));
        return _mm_movemask_epi8(_mm_cmpeq_epi8(any, _mm_setzero_si128())) != 0xFFFF;
#else
        std::uint64_t w[kTileCols / 8];
        std::memcpy(w, p, sizeof w);
        std::uint64_t any = 0;
        for (std::uint64_t v : w)
            any |= v;
        return any != 0;
#endif
    }
    for (int i = 0; i < n; ++i) {
        if (p[i] != 0)
            return true;
    }
    return false;
}

// Groups of mask pixels whose grown rectangles are pairwise disjoint: the mask's nonzero pixels per
// tile, tiles joined to the groups their rectangles overlap, then groups merged until none overlap.
void find_groups(const cv::Mat &mask, int pad, Workspace &ws) {
    const int rows = mask.rows, cols = mask.cols;
    const int tx = (cols + kTileCols - 1) / kTileCols, ty = (rows + kTileRows - 1) / kTileRows;
    ws.tiles.assign(static_cast<std::size_t>(tx) * static_cast<std::size_t>(ty), Box{});
    for (int y = 0; y < rows; ++y) {
        const std::uint8_t *m = mask.ptr<std::uint8_t>(y);
        Box *tile_row = ws.tiles.data() + static_cast<std::size_t>(y / kTileRows) * static_cast<std::size_t>(tx);
        for (int t = 0; t < tx; ++t) {
            const int a = t * kTileCols, n = std::min(kTileCols, cols - a);
            if (!any_nonzero(m + a, n))
                continue;
            int first = a, last = a + n - 1;
            while (m[first] == 0)
                ++first;
            while (m[last] == 0)
                --last;
            tile_row[t].add({first, y, last, y});
        }
    }
    ws.groups.clear();
    for (const Box &t : ws.tiles) {
        if (t.empty())
            continue;
        Box g = t;
        Box r = g.grown(pad, cols, rows);
        for (std::size_t i = 0; i < ws.groups.size();) {
            if (ws.groups[i].grown(pad, cols, rows).overlaps(r)) {
                g.add(ws.groups[i]);
                r = g.grown(pad, cols, rows);
                ws.groups[i] = ws.groups.back();
                ws.groups.pop_back();
                i = 0;
            } else {
                ++i;
            }
        }
        ws.groups.push_back(g);
    }
}

// a[x] / b[x] = the maximum / minimum of s over the 2r+1 bytes of its row around x, clipped to the
// row's w bytes.
static inline void clipped_row_minmax(const std::uint8_t *s, std::uint8_t *a, std::uint8_t *b, int x, int w, int r) {
    std::uint8_t mx = s[x], mn = s[x];
    for (int k = std::max(0, x - r); k <= std::min(w - 1, x + r); ++k) {
        mx = static_cast<std::uint8_t>(mx | s[k]);
        mn = static_cast<std::uint8_t>(mn & s[k]);
    }
    a[x] = mx;
    b[x] = mn;
}

// The horizontal pass of morph: hmax / hmin = the maximum / minimum of src over the 2r+1 bytes of
// its row around each byte (clipped); R > 0: r fixed at compile time.
template <int R>
static inline void morph_rows(const std::uint8_t *__restrict src, std::uint8_t *__restrict hmax,
                              std::uint8_t *__restrict hmin, int w, int h, int r) {
    const std::size_t uw = static_cast<std::size_t>(w);
    for (int y = 0; y < h; ++y) {
        const std::uint8_t *__restrict s = src + static_cast<std::size_t>(y) * uw;
        std::uint8_t *__restrict a = hmax + static_cast<std::size_t>(y) * uw;
        std::uint8_t *__restrict b = hmin + static_cast<std::size_t>(y) * uw;
        const int lo = std::min(r, w), hi = std::max(lo, w - r);
        for (int x = 0; x < lo; ++x)
            clipped_row_minmax(s, a, b, x, w, r);
        if (R > 0) {
            for (int x = lo; x < hi; ++x) {
                std::uint8_t mx = s[x], mn = s[x];
                for (int k = 1; k <= R; ++k) {
                    mx = static_cast<std::uint8_t>(mx | s[x - k] | s[x + k]);
                    mn = static_cast<std::uint8_t>(mn & s[x - k] & s[x + k]);
                }
                a[x] = mx;
                b[x] = mn;
            }
        } else {
            for (int x = lo; x < hi; ++x)
                clipped_row_minmax(s, a, b, x, w, r);
        }
        for (int x = hi; x < w; ++x)
            clipped_row_minmax(s, a, b, x, w, r);
    }
}

// The vertical pass of morph with the radius R fixed at compile time: grown / shrunk = the maximum /
// minimum of hmax / hmin over the 2R+1 rows around each row (a row outside is the centre row).
template <int R>
static inline void morph_cols_fixed(const std::uint8_t *__restrict hmax, const std::uint8_t *__restrict hmin,
                                    std::uint8_t *__restrict grown, std::uint8_t *__restrict shrunk, int w, int h) {
    const std::size_t uw = static_cast<std::size_t>(w);
    constexpr int kRows = 2 * R + 1;
    for (int y = 0; y < h; ++y) {
        const std::size_t o = static_cast<std::size_t>(y) * uw;
        std::uint8_t *__restrict g = grown + o, *__restrict s = shrunk + o;
        const std::uint8_t *ra[kRows], *rb[kRows];
        for (int k = -R; k <= R; ++k) {
            const std::size_t v = static_cast<std::size_t>(y + k < 0 || y + k >= h ? y : y + k) * uw;
            ra[k + R] = hmax + v;
            rb[k + R] = hmin + v;
        }
        for (int x = 0; x < w; ++x) {
            std::uint8_t mx = ra[0][x], mn = rb[0][x];
            for (int k = 1; k < kRows; ++k) {
                mx = static_cast<std::uint8_t>(mx | ra[k][x]);
                mn = static_cast<std::uint8_t>(mn & rb[k][x]);
            }
            g[x] = mx;
            s[x] = mn;
        }
    }
}

// The vertical pass of morph for any radius r: over the rows clipped to the buffer.
static inline void morph_cols_any(const std::uint8_t *__restrict hmax, const std::uint8_t *__restrict hmin,
                                  std::uint8_t *__restrict grown, std::uint8_t *__restrict shrunk, int w, int h,
                                  int r) {
    const std::size_t uw = static_cast<std::size_t>(w);
    for (int y = 0; y < h; ++y) {
        const std::size_t o = static_cast<std::size_t>(y) * uw;
        std::uint8_t *__restrict g = grown + o, *__restrict s = shrunk + o;
        std::memcpy(g, hmax + o, uw);
        std::memcpy(s, hmin + o, uw);
        for (int v = std::max(0, y - r); v <= std::min(h - 1, y + r); ++v) {
            const std::uint8_t *__restrict a = hmax + static_cast<std::size_t>(v) * uw, *__restrict b =
                                                                                            hmin +
                                                                                            static_cast<std::size_t>(
                                                                                                v) *
                                                                                                uw;
            for (int x = 0; x < w; ++x) {
                g[x] = static_cast<std::uint8_t>(g[x] | a[x]);
                s[x] = static_cast<std::uint8_t>(s[x] & b[x]);
            }
        }
    }
}

// grown / shrunk = the maximum / minimum of src (0 / 0xFF bytes, w x h) over the (2r+1)^2 square
// around each pixel, the square clipped to the buffer (so outside counts as neither: a position
// outside is replaced by the centre, which OR and AND leave unchanged). tmp: 2 w h bytes. R > 0: the
// radius fixed at compile time (the loops then vectorise), else r.
template <int R>
void morph(const std::uint8_t *__restrict src, std::uint8_t *__restrict tmp, std::uint8_t *__restrict grown,
           std::uint8_t *__restrict shrunk, int w, int h, int r) {
    if (R > 0)
        r = R;
    const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    std::uint8_t *__restrict hmax = tmp, *__restrict hmin = tmp + n;
    morph_rows<R>(src, hmax, hmin, w, h, r);
    if constexpr (R > 0)
        morph_cols_fixed<R>(hmax, hmin, grown, shrunk, w, h);
    else
        morph_cols_any(hmax, hmin, grown, shrunk, w, h, r);
}

void morph_any(const std::uint8_t *src, std::uint8_t *tmp, std::uint8_t *grown, std::uint8_t *shrunk, int w, int h,
               int r) {
    switch (r) {
        case 1:
            return morph<1>(src, tmp, grown, shrunk, w, h, r);
        case 2:
            return morph<2>(src, tmp, grown, shrunk, w, h, r);
        case 3:
            return morph<3>(src, tmp, grown, shrunk, w, h, r);
        case 4:
            return morph<4>(src, tmp, grown, shrunk, w, h, r);
        default:
            return morph<0>(src, tmp, grown, shrunk, w, h, r);
    }
}

struct Params {
    int band, sure, win;
    double min_contrast2, fraction;
};

// One row of the band (grown and not shrunk, in the field of view) and of the classes.
void classify(const std::uint8_t *__restrict g, const std::uint8_t *__restrict s, const std::uint8_t *deep,
              const std::uint8_t *near, const std::uint8_t *__restrict f, std::uint8_t *__restrict band,
              std::uint8_t *__restrict cls, int w) {
    for (int x = 0; x < w; ++x) {
        const std::uint8_t in = static_cast<std::uint8_t>(-static_cast<int>(f[x] != 0));
        band[x] = static_cast<std::uint8_t>(g[x] & ~s[x] & in);
        cls[x] = static_cast<std::uint8_t>((deep[x] & kObject) | (~near[x] & in & kBackground));
    }
}

// The band (0xFF: re-decide) and the classes of rectangle r into ws.band / ws.cls (w x h each).
void build_maps(const cv::Mat &fov, const cv::Mat &mask, const Box &r, const Params &p, Workspace &ws) {
    const int w = r.x1 - r.x0 + 1, h = r.y1 - r.y0 + 1;
    const std::size_t area = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    for (auto *b : {&ws.nz, &ws.grown, &ws.shrunk, &ws.band, &ws.cls}) {
        if (b->size() < area)
            b->resize(area);
    }
    if (ws.tmp.size() < 2 * area)
        ws.tmp.resize(2 * area);
    if (ws.ones.size() < static_cast<std::size_t>(w))
        ws.ones.assign(static_cast<std::size_t>(w), 0xFF);
    for (int y = 0; y < h; ++y) {
        const std::uint8_t *__restrict m = mask.ptr<std::uint8_t>(r.y0 + y) + r.x0;
        std::uint8_t *__restrict n = ws.nz.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
        for (int x = 0; x < w; ++x)
            n[x] = static_cast<std::uint8_t>(-static_cast<int>(m[x] != 0));
    }
    // Band: within `band` of the boundary on either side. References: object pixels `sure` deep inside
    // the mask, background pixels `sure` outside it and inside the field of view.
    morph_any(ws.nz.data(), ws.tmp.data(), ws.grown.data(), ws.shrunk.data(), w, h, p.band);
    const std::uint8_t *deep = ws.shrunk.data(), *near = ws.grown.data();
    if (p.sure != p.band) {
        for (auto *b : {&ws.deep, &ws.near}) {
            if (b->size() < area)
                b->resize(area);
        }
        morph_any(ws.nz.data(), ws.tmp.data(), ws.near.data(), ws.deep.data(), w, h, p.sure);
        deep = ws.deep.data();
        near = ws.near.data();
    }
    // Classes: kObject where deep, kBackground where not near and in the field of view (deep implies
    // near, so the two never meet); all four maps are 0 / 0xFF bytes.
    for (int y = 0; y < h; ++y) {
        const std::size_t o = static_cast<std::size_t>(y) * static_cast<std::size_t>(w);
        const std::uint8_t *f = fov.empty() ? ws.ones.data() : fov.ptr<std::uint8_t>(r.y0 + y) + r.x0;
        classify(ws.grown.data() + o, ws.shrunk.data() + o, deep + o, near + o, f, ws.band.data() + o,
                 ws.cls.data() + o, w);
    }
}

using F2 = double __attribute__((vector_size(16)));

// Lane k of two window sums as a pair of doubles.
template <class V>
F2 lanes(const V &a, const V &b, int k) {
    using Lane = std::remove_reference_t<decltype(a[0])>;
    return F2{static_cast<double>(static_cast<Lane>(a[k])), static_cast<double>(static_cast<Lane>(b[k]))};
}

// The 8 lanes of two window sums as pairs of doubles: {object count, B, G, R, background ...}.
template <class V>
void to_pairs(const V &a, const V &b, F2 (&out)[8]) {
#ifdef BRACE_REFINE_SSE2
    if constexpr (std::is_same_v<V, Sum16>) { // interleave the two, widen to 32 bits, convert
        const __m128i x = reinterpret_cast<__m128i>(a), y = reinterpret_cast<__m128i>(b), z = _mm_setzero_si128();
        const __m128i lo = _mm_unpacklo_epi16(x, y), hi = _mm_unpackhi_epi16(x, y);
        const __m128i q[4] = {_mm_unpacklo_epi16(lo, z), _mm_unpackhi_epi16(lo, z), _mm_unpacklo_epi16(hi, z),
                              _mm_unpackhi_epi16(hi, z)};
        for (int i = 0; i < 4; ++i) {
            out[2 * i] = reinterpret_cast<F2>(_mm_cvtepi32_pd(q[i]));
            out[2 * i + 1] = reinterpret_cast<F2>(_mm_cvtepi32_pd(_mm_srli_si128(q[i], 8)));
        }
        return;
    }
#endif
    for (int k = 0; k < 8; ++k)
        out[k] = lanes(a, b, k);
}

// Decides the n band pixels of a row (columns px, window sums win, colours c: the row from the
// rectangle's left edge) into out; returns the number changed. In doubles, in the order the model
// states them, two pixels per vector (each lane rounds as the scalar code would). Where a window
// has no object or no background reference, or |O - B| < min_contrast, the raw value stays.
// win and px hold n + 1 entries (an odd n is padded).
template <class V>
int decide_row(int n, V *win, int *px, const std::uint8_t *c, std::uint8_t *out, const Params &p) {
    if (n % 2 != 0) {
        win[n] = V{};
        px[n] = px[n - 1];
    }
    int changed = 0;
    for (int i = 0; i < n; i += 2) {
        F2 v[8];
        to_pairs(win[i], win[i + 1], v);
        const F2 &no = v[0], &nb = v[4];
        const int x0 = 3 * px[i], x1 = 3 * px[i + 1];
        F2 dd = {0, 0}, de = {0, 0};
        for (int ch = 0; ch < 3; ++ch) {
            const F2 bm = v[5 + ch] / nb;
            const F2 d = v[1 + ch] / no - bm; // O - B
            dd += d * d;
            de += d * (F2{static_cast<double>(c[x0 + ch]), static_cast<double>(c[x1 + ch])} - bm); // (c - B).(O - B)
        }
        for (int j = 0; j < 2 && i + j < n; ++j) {
            if (no[j] == 0 || nb[j] == 0 || dd[j] < p.min_contrast2)
                continue;
            const std::uint8_t val = de[j] >= p.fraction * dd[j] ? 255 : 0;
            std::uint8_t &o = out[px[i + j]];
            if (val != o) {
                o = val;
                ++changed;
            }
        }
    }
    return changed;
}

// The first i >= x with b[i] != skip (b: 0 / 0xFF bytes), or n; eight bytes at a time.
int next_set(const std::uint8_t *b, int x, int n, std::uint8_t skip) {
    const std::uint64_t all = skip == 0 ? 0 : ~std::uint64_t{0};
    for (; x + 8 <= n; x += 8) {
        std::uint64_t word;
        std::memcpy(&word, b + x, 8);
        if (word != all) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
            return x + __builtin_ctzll(word ^ all) / 8;
#else
            break;
#endif
        }
    }
    while (x < n && b[x] == skip)
        ++x;
    return x;
}

// The lanes a pixel's {1, B, G, R} goes to, per class: object 0..3, background 4..7, none for
// a pixel of neither.
template <class V>
static inline void class_lanes(V (&by_class)[4]) {
    using Lane = std::remove_reference_t<decltype(V{}[0])>;
    for (V &v : by_class)
        v = V{};
    for (int i = 0; i < 4; ++i) {
        by_class[kObject][i] = static_cast<Lane>(~Lane{0});
        by_class[kBackground][i + 4] = static_cast<Lane>(~Lane{0});
    }
}

// Sizes the buffers of scan_rect for rectangle r and points ws.rows at its image rows.
template <class V>
static inline void prepare_scan(const cv::Mat &bgr, const Box &r, Workspace &ws, Sums<V> &sums) {
    const int w = r.x1 - r.x0 + 1, h = r.y1 - r.y0 + 1;
    const std::size_t uw = static_cast<std::size_t>(w);
    sums.col.resize(uw);
    sums.prefix.resize(uw + 1);
    ws.col_row.assign(uw, INT_MIN);
    ws.rows.resize(static_cast<std::size_t>(h));
    for (int y = 0; y < h; ++y)
        ws.rows[static_cast<std::size_t>(y)] = bgr.ptr<std::uint8_t>(r.y0 + y) + 3 * r.x0;
    ws.px.resize(uw + 1);
    sums.win.resize(uw + 1);
}

// The window sums of the run x..end of band pixels on row y (w x h rectangle) into sums.win and
// their columns into ws.px from index n; returns the next index. The run's window columns are
// summed (a column's sum slides down a row when the column was used on the row above, else is
// summed afresh), then prefix-summed along the run; each window sum is a difference of two prefixes.
// add(a, v, u, plus): scan_rect's a += or -= pixel (v, u)'s term.
template <class V, class Add>
static inline int run_sums(const Add &add, int y, int x, int end, int w, int h, int win, Workspace &ws, Sums<V> &sums,
                           int n) {
    const int y0 = std::max(0, y - win), y1 = std::min(h - 1, y + win);
    const int u0 = std::max(0, x - win), u1 = std::min(w - 1, end + win);
    V *pre = sums.prefix.data() - u0; // pre[u + 1]: columns u0..u
    pre[u0] = V{};
    // The row that enters these columns' windows on the next row: its colours and classes are far
    // from this row's in memory, and the next row's band is most likely near this run.
    if (y + 1 + win <= h - 1) {
        const std::size_t v = static_cast<std::size_t>(y + 1 + win);
        const std::uint8_t *c = ws.rows[v] + 3 * u0;
        for (int b = 0; b < 3 * (u1 - u0 + 1); b += 64)
            __builtin_prefetch(c + b);
        __builtin_prefetch(ws.cls.data() + v * static_cast<std::size_t>(w) + static_cast<std::size_t>(u0));
    }
    for (int u = u0; u <= u1; ++u) {
        V &a = sums.col[static_cast<std::size_t>(u)];
        int &at = ws.col_row[static_cast<std::size_t>(u)];
        if (at == y - 1) {
            if (y - 1 - win >= 0)
                add(a, y - 1 - win, u, false);
            if (y + win <= h - 1)
                add(a, y + win, u, true);
        } else if (at != y) {
            a = V{};
            for (int v = y0; v <= y1; ++v)
                add(a, v, u, true);
        }
        at = y;
        pre[u + 1] = pre[u] + a;
    }
    for (int q = x; q <= end; ++q, ++n) {
        sums.win[static_cast<std::size_t>(n)] = pre[std::min(w - 1, q + win) + 1] - pre[std::max(0, q - win)];
        ws.px[static_cast<std::size_t>(n)] = q;
    }
    return n;
}

// Re-decides the band pixels of rectangle r (ws.band, ws.cls built); returns the number changed.
// Per row: the window sums of each run of band pixels (run_sums), then the row's decisions at once.
// All sums are integers: the same in any order.
template <class V>
int scan_rect(const cv::Mat &bgr, cv::Mat &mask, const Box &r, const Params &p, Workspace &ws, Sums<V> &sums) {
    const int w = r.x1 - r.x0 + 1, h = r.y1 - r.y0 + 1;
    const std::size_t uw = static_cast<std::size_t>(w);
    prepare_scan(bgr, r, ws, sums);
    V by_class[4];
    class_lanes(by_class);
    // a += or -= pixel (v, u)'s term (by reference: no vector return values).
    const auto add = [&](V &a, int v, int u, bool plus) {
        const std::uint8_t *q = ws.rows[static_cast<std::size_t>(v)] + 3 * u;
        const V &keep = by_class[ws.cls[static_cast<std::size_t>(v) * uw + static_cast<std::size_t>(u)] & 3];
#ifdef BRACE_REFINE_SSE2
        V c;
        if constexpr (std::is_same_v<V, Sum16>) { // bytes {1, B, G, R} widened to 16 bits, twice
            const std::uint32_t bytes = 1u | static_cast<std::uint32_t>(q[0]) << 8 |
                                        static_cast<std::uint32_t>(q[1]) << 16 | static_cast<std::uint32_t>(q[2]) << 24;
            const __m128i x = _mm_unpacklo_epi8(_mm_cvtsi32_si128(static_cast<int>(bytes)), _mm_setzero_si128());
            c = reinterpret_cast<V>(_mm_unpacklo_epi64(x, x)) & keep;
        } else {
            c = V{1, q[0], q[1], q[2], 1, q[0], q[1], q[2]} & keep;
        }
#else
        const V c = V{1, q[0], q[1], q[2], 1, q[0], q[1], q[2]} & keep;
#endif
        if (plus) {
            a += c;
        } else {
            a -= c;
        }
    };
    int changed = 0;
    for (int y = 0; y < h; ++y) {
        const std::uint8_t *b = ws.band.data() + static_cast<std::size_t>(y) * uw;
        int n = 0;
        for (int x = 0; x < w; ++x) {
            x = next_set(b, x, w, 0);
            if (x == w)
                break;
            const int end = next_set(b, x, w, 0xFF) - 1;
            n = run_sums(add, y, x, end, w, h, p.win, ws, sums, n);
            x = end;
        }
        if (n == 0)
            continue;
        changed += decide_row(n, sums.win.data(), ws.px.data(), ws.rows[static_cast<std::size_t>(y)],
                              mask.ptr<std::uint8_t>(r.y0 + y) + r.x0, p);
    }
    return changed;
}

} // namespace

int refine_mask(const cv::Mat &bgr, const cv::Mat &fov, cv::Mat &mask, const RefineOptions &opt) {
    if (!opt.enabled || bgr.empty() || bgr.type() != CV_8UC3 || mask.type() != CV_8UC1 || mask.size() != bgr.size()) {
        return 0;
    }
    if (!fov.empty() && (fov.type() != CV_8UC1 || fov.size() != bgr.size()))
        return 0;
    const int band = std::max(1, opt.band_px), sure = std::max(1, opt.sure_px), win = std::max(sure, opt.window_px);
    const Params p{band, sure, win, opt.min_contrast * opt.min_contrast, opt.fraction};
    // Every decision looks at most this far from the mask pixels (band, then window, then class).
    const int pad = std::max(band, sure) + win + 1;
    thread_local Workspace ws;
    find_groups(mask, pad, ws);
    // Each group's rectangle is read (morphology, classes) before any of its pixels is written, and
    // the rectangles are disjoint: the decisions read the raw mask only.
    int changed = 0;
    for (const Box &g : ws.groups) {
        const Box r = g.grown(pad, mask.cols, mask.rows);
        build_maps(fov, mask, r, p, ws);
        changed +=
            win <= kMaxWindow16 ? scan_rect(bgr, mask, r, p, ws, ws.s16) : scan_rect(bgr, mask, r, p, ws, ws.s32);
    }
    return changed;
}

} // namespace brace::vision
