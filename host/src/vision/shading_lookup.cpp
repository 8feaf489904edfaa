// The shading model's per-pixel test over a frame (see brace/shading_model.hpp): a cell's test is
// computed once per frame, then each pixel costs a projection, a squared norm and three comparisons.
// The AVX2 form takes 16 pixels of one cell at a time and is shading_decision operation for operation
// (the same float fused multiply-adds), so both give the same mask.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <tuple>

#include "bgr_planes.hpp"
#include "brace/shading_model.hpp"

namespace brace::vision {

std::uint8_t shading_decision(const CellTest &t, float floor2, float cone, int b, int g, int r) {
    const float fb = static_cast<float>(b), fg = static_cast<float>(g), fr = static_cast<float>(r);
    const float p = std::fma(t.u[2], fr, std::fma(t.u[1], fg, t.u[0] * fb));
    const float n2 = std::fma(fr, fr, std::fma(fg, fg, fb * fb));
    const float lim = std::fma(cone * p, p, floor2);
    const bool background = n2 <= lim && p >= t.lo && p <= t.hi;
    return background ? 0 : 255;
}

namespace {

// The brightness field at the centres of one row of cells: along a row the exponent is a quadratic
// a + b x + c x^2, so each value is the previous one times a ratio that itself grows by a constant
// factor (three exp per row instead of one per cell).
void row_brightness(const FrameLight &light, const ShadingModel &m, int cy, std::vector<double> &g) {
    const auto &q = light.brightness_poly;
    const double h = m.cell_px / static_cast<double>(m.image_size.width);
    const double y = (cy + 0.5) * m.cell_px / static_cast<double>(m.image_size.height);
    const double a = q[0] + q[2] * y + q[5] * y * y, b = q[1] + q[4] * y, c = q[3];
    const double x0 = 0.5 * h;
    double v = std::exp(a + b * x0 + c * x0 * x0), ratio = std::exp(b * h + c * h * h + 2 * c * h * x0);
    const double growth = std::exp(2 * c * h * h);
    g.resize(static_cast<std::size_t>(m.cols));
    for (auto &out : g) {
        out = v;
        v *= ratio;
        ratio *= growth;
    }
}

// The box of colours c with |c_k - e_k| <= h around the cell's expected colour e = P u (P: the local
// sheet's brightness): inside the cone when sqrt(3) h <= floor (|c - e| bounds the distortion) and
// within the brightness bounds when h (u_b + u_g + u_r) keeps p there; half a level less for rounding.
// (Casts instead of floor and ceil: the values are positive, and this runs for every cell of a frame.)
void set_box(CellTest &t, float floor_over_sqrt3, float brightness) {
    const float sum_u = t.u[0] + t.u[1] + t.u[2];
    const float h = std::min(floor_over_sqrt3, std::min(brightness - t.lo, t.hi - brightness) / sum_u) - 0.5f;
    for (int k = 0; k < 3; ++k) {
        const float e = t.u[k] * brightness;
        if (!(h >= 1 && e - h >= 0 && e + h <= 255)) { // too small (or no colour): no pixel skips the test
            t.box[k] = 255;
            t.box[3 + k] = 0;
            continue;
        }
        const int low = static_cast<int>(e - h);
        t.box[k] = static_cast<std::uint8_t>(low + (static_cast<float>(low) < e - h));
        t.box[3 + k] = static_cast<std::uint8_t>(static_cast<int>(e + h));
    }
}

// Per row of cells, the first and last + 1 cell a field-of-view pixel lies in.
std::vector<std::pair<int, int>> cells_in_view(const ShadingModel &m, const ViewSpans &spans) {
    std::vector<std::pair<int, int>> range(static_cast<std::size_t>(m.rows), {m.cols, 0});
    for (std::size_t y = 0; y < spans.size(); ++y) {
        const auto [from, to] = spans[y];
        if (from == to)
            continue;
        auto &r = range[y / static_cast<std::size_t>(m.cell_px)];
        r = {std::min(r.first, from / m.cell_px), std::max(r.second, (to - 1) / m.cell_px + 1)};
    }
    return range;
}

} // namespace

ViewSpans view_spans(const cv::Mat &fov, cv::Size size) {
    ViewSpans spans(static_cast<std::size_t>(size.height), {0, size.width});
    for (int y = 0; !fov.empty() && y < size.height; ++y)
        spans[static_cast<std::size_t>(y)] = nonzero_span(fov.ptr<std::uint8_t>(y), size.width);
    return spans;
}

void ShadingSegmenter::cell_tests(const FrameLight &light, const ViewSpans &spans, std::vector<CellTest> &tests) const {
    const ShadingModel &m = model_;
    tests.resize(m.colour.size());
    const auto in_view = cells_in_view(m, spans);
    std::vector<double> g;
    const Eigen::Vector3f white = light.white.cast<float>();
    const float alpha_lo = static_cast<float>(m.tol.alpha_lo), alpha_hi = static_cast<float>(m.tol.alpha_hi);
    const float floor_over_sqrt3 = static_cast<float>(m.tol.chroma_floor / std::sqrt(3.0));
    for (int cy = 0; cy < m.rows; ++cy) {
        const auto [first, end] = in_view[static_cast<std::size_t>(cy)];
        if (first >= end)
            continue;
        row_brightness(light, m, cy, g);
        for (int cx = first; cx < end; ++cx) {
            const Eigen::Vector3f e = m.cell(cx, cy).cwiseProduct(white);
            const float norm = std::max(e.norm(), 1e-6f);
            CellTest &t = tests[static_cast<std::size_t>(cy * m.cols + cx)];
            for (int k = 0; k < 3; ++k)
                t.u[k] = e(k) / norm;
            const float brightness = static_cast<float>(g[static_cast<std::size_t>(cx)]) * norm;
            t.lo = alpha_lo * brightness;
            t.hi = alpha_hi * brightness;
            set_box(t, floor_over_sqrt3, brightness);
        }
    }
}

namespace {

struct Cone {
    float floor2, cone; // d^2 <= floor2 + (cone - 1) p^2, as |c|^2 <= floor2 + cone p^2
};

Cone cone_of(const ShadingTolerances &t) {
    return {static_cast<float>(t.chroma_floor * t.chroma_floor),
            static_cast<float>(1.0 + t.chroma_slope * t.chroma_slope)};
}

// Pixels [x0, x1) of one row, one at a time; fov may be null.
void row_scalar(const std::uint8_t *p, const std::uint8_t *fov, std::uint8_t *out, int x0, int x1,
                const CellTest *cells, int cell_px, Cone c) {
    for (int x = x0; x < x1; ++x) {
        const std::uint8_t *q = p + 3 * x;
        const std::uint8_t v = shading_decision(cells[x / cell_px], c.floor2, c.cone, q[0], q[1], q[2]);
        out[x] = fov == nullptr || fov[x] != 0 ? v : 0;
    }
}

#if defined(__x86_64__) || defined(__i386__)
// 0xFFFFFFFF in each lane of 8 pixels that are background: shading_decision in vector form.
__attribute__((target("avx2,fma"))) inline __m256 background8(__m128i b, __m128i g, __m128i r, const CellTest &t,
                                                              __m256 floor2, __m256 cone) {
    const __m256 fb = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(b));
    const __m256 fg = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(g));
    const __m256 fr = _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(r));
    const __m256 p =
        _mm256_fmadd_ps(_mm256_set1_ps(t.u[2]), fr,
                        _mm256_fmadd_ps(_mm256_set1_ps(t.u[1]), fg, _mm256_mul_ps(_mm256_set1_ps(t.u[0]), fb)));
    const __m256 n2 = _mm256_fmadd_ps(fr, fr, _mm256_fmadd_ps(fg, fg, _mm256_mul_ps(fb, fb)));
    const __m256 lim = _mm256_fmadd_ps(_mm256_mul_ps(cone, p), p, floor2);
    const __m256 in_cone = _mm256_cmp_ps(n2, lim, _CMP_LE_OQ);
    const __m256 bright = _mm256_and_ps(_mm256_cmp_ps(p, _mm256_set1_ps(t.lo), _CMP_GE_OQ),
                                        _mm256_cmp_ps(p, _mm256_set1_ps(t.hi), _CMP_LE_OQ));
    return _mm256_and_ps(in_cone, bright);
}

// Shuffles that spread a cell's box bytes (B, G, R low, B, G, R high) over the B, G, R, B, ... phase
// of each of the three 16-byte parts of 16 interleaved pixels.
struct BoxShuffles {
    __m128i lo[3], hi[3];
    BoxShuffles() {
        for (int v = 0; v < 3; ++v) {
            alignas(16) std::int8_t l[16], h[16];
            for (int i = 0; i < 16; ++i) {
                l[i] = static_cast<std::int8_t>((16 * v + i) % 3);
                h[i] = static_cast<std::int8_t>(3 + (16 * v + i) % 3);
            }
            lo[v] = _mm_load_si128(reinterpret_cast<const __m128i *>(l));
            hi[v] = _mm_load_si128(reinterpret_cast<const __m128i *>(h));
        }
    }
};

// Whether all 16 pixels at q lie in the cell's box (each byte between its low and high bound).
__attribute__((target("avx2,fma"))) inline bool all_in_box(const BoxShuffles &bs, const std::uint8_t *q,
                                                           const CellTest &t) {
    const __m128i box = _mm_loadu_si128(reinterpret_cast<const __m128i *>(t.box));
    __m128i ok = _mm_set1_epi8(-1);
    for (int v = 0; v < 3; ++v) {
        const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i *>(q + 16 * v));
        const __m128i above = _mm_cmpeq_epi8(_mm_max_epu8(a, _mm_shuffle_epi8(box, bs.lo[v])), a);
        const __m128i below = _mm_cmpeq_epi8(_mm_min_epu8(a, _mm_shuffle_epi8(box, bs.hi[v])), a);
        ok = _mm_and_si128(ok, _mm_and_si128(above, below));
    }
    return _mm_movemask_epi8(ok) == 0xFFFF;
}

// Groups of 16 pixels from x0 (a multiple of 16) while the group ends by x1; returns where it stopped.
__attribute__((target("avx2,fma"))) int row_avx2(const std::uint8_t *p, const std::uint8_t *fov, std::uint8_t *out,
                                                 int x0, int x1, const CellTest *cells, int cell_px, Cone c) {
    static const BgrShuffles sh;
    static const BoxShuffles bs;
    const __m256 floor2 = _mm256_set1_ps(c.floor2), cone = _mm256_set1_ps(c.cone);
    const __m128i ones = _mm_set1_epi8(-1), zero = _mm_setzero_si128();
    int x = x0;
    for (; x + 16 <= x1; x += 16) {
        const CellTest &t = cells[x / cell_px];
        if (all_in_box(bs, p + 3 * x, t)) {
            _mm_storeu_si128(reinterpret_cast<__m128i *>(out + x), zero);
            continue;
        }
        __m128i ch[3];
        split_bgr16(sh, p + 3 * x, ch);
        const __m256 lo = background8(ch[0], ch[1], ch[2], t, floor2, cone);
        const __m256 hi =
            background8(_mm_srli_si128(ch[0], 8), _mm_srli_si128(ch[1], 8), _mm_srli_si128(ch[2], 8), t, floor2, cone);
        const __m256i w = _mm256_permute4x64_epi64(_mm256_packs_epi32(_mm256_castps_si256(lo), _mm256_castps_si256(hi)),
                                                   0xD8); // 16 x int16, in order
        __m128i fg = _mm_xor_si128(_mm_packs_epi16(_mm256_castsi256_si128(w), _mm256_extracti128_si256(w, 1)), ones);
        if (fov != nullptr) {
            const __m128i f = _mm_loadu_si128(reinterpret_cast<const __m128i *>(fov + x));
            fg = _mm_andnot_si128(_mm_cmpeq_epi8(f, zero), fg);
        }
        _mm_storeu_si128(reinterpret_cast<__m128i *>(out + x), fg);
    }
    return x;
}
#endif

} // namespace

void ShadingSegmenter::lookup(const cv::Mat &bgr, const cv::Mat &fov, const ViewSpans &spans,
                              const std::vector<CellTest> &tests, cv::Mat &out) const {
    const ShadingModel &m = model_;
    const Cone c = cone_of(m.tol);
    const int cols = bgr.cols;
#if defined(__x86_64__) || defined(__i386__)
    const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
#endif
    for (int y = 0; y < bgr.rows; ++y) {
        const std::uint8_t *p = bgr.ptr<std::uint8_t>(y);
        const std::uint8_t *f = fov.empty() ? nullptr : fov.ptr<std::uint8_t>(y);
        std::uint8_t *o = out.ptr<std::uint8_t>(y);
        const CellTest *cells = tests.data() + static_cast<std::size_t>(y / m.cell_px) * m.cols;
        // the span widened on the left to a multiple of 16: those pixels are outside the field of
        // view, so they come out 0 either way
        const auto [first, to] = spans[static_cast<std::size_t>(y)];
        const int from = first == to ? cols : first & ~15;
        std::memset(o, 0, static_cast<std::size_t>(from));
        int x = from;
#if defined(__x86_64__) || defined(__i386__)
        if (avx2)
            x = row_avx2(p, f, o, from, std::min(cols, (to + 15) & ~15), cells, m.cell_px, c);
#endif
        row_scalar(p, f, o, x, to, cells, m.cell_px, c);
        std::memset(o + std::max(x, to), 0, static_cast<std::size_t>(cols - std::max(x, to)));
    }
}

} // namespace brace::vision
