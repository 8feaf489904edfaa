// Histogram, Gaussian fit and the foreground table (see brace/bg_model.hpp).
#include "brace/bg_model.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <tuple>

#include "bgr_planes.hpp"

namespace brace::vision {

double BgModel::distance_of(double t) {
    return std::sqrt(-2.0 * std::log(t));
}

double BgModel::value(int ib, int ig, int ir) const {
    const double w = 256.0 / bins;
    const Eigen::Vector3d c((ib + 0.5) * w, (ig + 0.5) * w, (ir + 0.5) * w);
    const Eigen::Vector3d d = c - mean;
    const double m2 = d.dot(cov.ldlt().solve(d));
    return std::exp(-0.5 * m2);
}

BgHistogram::BgHistogram(int bins) : bins_(bins), counts_(static_cast<std::size_t>(bins) * bins * bins, 0) {}

Expected<std::uint64_t> BgHistogram::add(const cv::Mat &bgr, const cv::Mat &mask) {
    using R = Expected<std::uint64_t>;
    if (bgr.empty() || bgr.type() != CV_8UC3) {
        return R::fail("image is not 8-bit with 3 channels (it has " + std::to_string(bgr.channels()) + ")");
    }
    if (!mask.empty() && (mask.type() != CV_8UC1 || mask.size() != bgr.size())) {
        return R::fail("mask is not a one-channel 8-bit image of the image's size " + std::to_string(bgr.cols) + "x" +
                       std::to_string(bgr.rows));
    }
    std::uint64_t added = 0;
    for (int y = 0; y < bgr.rows; ++y) {
        const std::uint8_t *p = bgr.ptr<std::uint8_t>(y);
        const std::uint8_t *m = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(y);
        for (int x = 0; x < bgr.cols; ++x, p += 3) {
            if (m != nullptr && m[x] == 0)
                continue;
            const int ib = p[0] * bins_ / 256, ig = p[1] * bins_ / 256, ir = p[2] * bins_ / 256;
            ++counts_[(static_cast<std::size_t>(ib) * bins_ + ig) * bins_ + ir];
            ++added;
        }
    }
    if (added == 0)
        return R::fail("mask selects no pixels (it is all 0)");
    total_ += added;
    return R::ok(added);
}

std::string bg_params_problem(int bins, std::optional<double> threshold) {
    if (bins < 1 || bins > 256)
        return "bins " + std::to_string(bins) + " is outside 1..256";
    if (threshold && !(*threshold > 0 && *threshold < 1)) {
        return "threshold " + std::to_string(*threshold) + " is outside (0, 1)";
    }
    return "";
}

namespace {

// The count of bin (ib, ig, ir) of an n^3 histogram.
std::uint64_t bin_count(const std::vector<std::uint64_t> &counts, int n, int ib, int ig, int ir) {
    return counts[(static_cast<std::size_t>(ib) * n + ig) * n + ir];
}

// The histogram's per-channel marginals into m, its mean and covariance (pixels at bin centres).
void fit_moments(const BgHistogram &hist, BgModel &m) {
    const int n = m.bins;
    const double w = 256.0 / n;
    for (auto &mg : m.marginals)
        mg.assign(static_cast<std::size_t>(n), 0.0);
    Eigen::Vector3d s1 = Eigen::Vector3d::Zero();
    Eigen::Matrix3d s2 = Eigen::Matrix3d::Zero();
    for (int ib = 0; ib < n; ++ib) {
        for (int ig = 0; ig < n; ++ig) {
            for (int ir = 0; ir < n; ++ir) {
                const double c = static_cast<double>(bin_count(hist.counts(), n, ib, ig, ir));
                if (c == 0)
                    continue;
                const Eigen::Vector3d x((ib + 0.5) * w, (ig + 0.5) * w, (ir + 0.5) * w);
                s1 += c * x;
                s2 += c * x * x.transpose();
                m.marginals[0][ib] += c;
                m.marginals[1][ig] += c;
                m.marginals[2][ir] += c;
            }
        }
    }
    const double total = static_cast<double>(m.pixels);
    m.mean = s1 / total;
    // Sheppard's correction: counts at bin centres lose the spread within a bin, w^2 / 12 per channel.
    // It also keeps the covariance invertible for a background of one flat colour.
    m.cov = s2 / total - m.mean * m.mean.transpose() + Eigen::Matrix3d::Identity() * (w * w / 12.0);
}

// The automatic threshold: the value below which kAutoThresholdQuantile of the training pixels lie,
// as a Mahalanobis radius, times kAutoDistanceFactor.
double auto_threshold(const BgHistogram &hist, const BgModel &m) {
    const int n = m.bins;
    std::vector<std::pair<double, double>> vc; // (value, count) of occupied bins
    for (int ib = 0; ib < n; ++ib) {
        for (int ig = 0; ig < n; ++ig) {
            for (int ir = 0; ir < n; ++ir) {
                const auto c = bin_count(hist.counts(), n, ib, ig, ir);
                if (c != 0)
                    vc.emplace_back(m.value(ib, ig, ir), static_cast<double>(c));
            }
        }
    }
    std::sort(vc.begin(), vc.end());
    const double total = static_cast<double>(m.pixels);
    double acc = 0, q = vc.front().first;
    for (const auto &[v, c] : vc) {
        acc += c;
        q = v;
        if (acc >= kAutoThresholdQuantile * total)
            break;
    }
    const double d = kAutoDistanceFactor * BgModel::distance_of(std::min(q, 1.0 - 1e-12));
    return std::clamp(std::exp(-0.5 * d * d), 1e-300, 0.5);
}

} // namespace

Expected<BgModel> fit_bg_model(const BgHistogram &hist, double threshold) {
    using R = Expected<BgModel>;
    if (hist.total() == 0)
        return R::fail("the background model has no training pixels (every mask was empty)");
    BgModel m;
    m.bins = hist.bins();
    m.pixels = hist.total();
    fit_moments(hist, m);
    if (threshold > 0) {
        m.threshold = threshold;
        m.threshold_auto = false;
    } else {
        m.threshold = auto_threshold(hist, m);
        m.threshold_auto = true;
    }
    return R::ok(m);
}

Segmenter::Segmenter(const BgModel &model, double threshold, RefineOptions refine)
    : refine_(refine), bins_(model.bins), table_(static_cast<std::size_t>(model.bins) * model.bins * model.bins) {
    const int n = bins_;
    for (int k = 0; k <= 8; ++k) {
        if ((1 << k) == n)
            shift_ = 8 - k;
    }
    for (int v = 0; v < 256; ++v) {
        const std::uint32_t b = static_cast<std::uint32_t>(model.bin_of(v));
        lut_b_[v] = b * static_cast<std::uint32_t>(n * n);
        lut_g_[v] = b * static_cast<std::uint32_t>(n);
        lut_r_[v] = b;
    }
    for (int ib = 0; ib < n; ++ib) {
        for (int ig = 0; ig < n; ++ig) {
            for (int ir = 0; ir < n; ++ir) {
                table_[(static_cast<std::size_t>(ib) * n + ig) * n + ir] =
                    model.value(ib, ig, ir) < threshold ? 255 : 0;
            }
        }
    }
}

Expected<cv::Mat> Segmenter::segment(const cv::Mat &bgr, const cv::Mat &fov) const {
    using R = Expected<cv::Mat>;
    if (bgr.empty() || bgr.depth() != CV_8U || bgr.channels() != 3) {
        return R::fail("image is not 8-bit colour with 3 channels (it has " + std::to_string(bgr.channels()) + ")");
    }
    if (!fov.empty() && (fov.type() != CV_8UC1 || fov.size() != bgr.size())) {
        return R::fail("field-of-view mask is not a one-channel 8-bit image of the image's size " +
                       std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " (it is " +
                       std::to_string(fov.cols) + "x" + std::to_string(fov.rows) + ", " +
                       std::to_string(fov.channels()) + " channels)");
    }
    cv::Mat out(bgr.size(), CV_8UC1);
    segment_into(bgr, fov, out);
    if (refine_.enabled)
        refine_mask(bgr, fov, out, refine_);
    return R::ok(out);
}

namespace {

// The inner loops, one row each. `fov` may be null. The power-of-two form computes the index with
// shifts (no LUT reads), the general form with three 256-entry LUTs.
void row_shift(const std::uint8_t *p, const std::uint8_t *fov, std::uint8_t *out, int cols, const std::uint8_t *table,
               int shift, int k) {
    const int k2 = 2 * k;
    if (fov != nullptr) {
        for (int x = 0; x < cols; ++x, p += 3) {
            const unsigned idx = (static_cast<unsigned>(p[0] >> shift) << k2) |
                                 (static_cast<unsigned>(p[1] >> shift) << k) | static_cast<unsigned>(p[2] >> shift);
            out[x] = static_cast<std::uint8_t>(table[idx] & (fov[x] != 0 ? 0xFF : 0));
        }
    } else {
        for (int x = 0; x < cols; ++x, p += 3) {
            const unsigned idx = (static_cast<unsigned>(p[0] >> shift) << k2) |
                                 (static_cast<unsigned>(p[1] >> shift) << k) | static_cast<unsigned>(p[2] >> shift);
            out[x] = table[idx];
        }
    }
}

void row_lut(const std::uint8_t *p, const std::uint8_t *fov, std::uint8_t *out, int cols, const std::uint8_t *table,
             const std::uint32_t *lb, const std::uint32_t *lg, const std::uint32_t *lr) {
    for (int x = 0; x < cols; ++x, p += 3) {
        const std::uint8_t v = table[lb[p[0]] + lg[p[1]] + lr[p[2]]];
        out[x] = fov == nullptr ? v : static_cast<std::uint8_t>(v & (fov[x] != 0 ? 0xFF : 0));
    }
}

#if defined(__x86_64__) || defined(__i386__)
// SSSE3 form of row_shift for bins <= 32 (the index fits 16 bits): 16 pixels at a time, the three
// channels split out of the interleaved BGR bytes by byte shuffles, shifted and combined into 16-bit
// table indices in vector registers; then 16 table reads; then the field of view applied 16 bytes at
// a time over each block (kept in L1). The table read is the only scalar step left.
__attribute__((target("ssse3"))) int row_shift_ssse3(const std::uint8_t *p, const std::uint8_t *fov, std::uint8_t *out,
                                                     int cols, const std::uint8_t *table, int shift, int k) {
    static const BgrShuffles sh;
    const __m128i zero = _mm_setzero_si128();
    const __m128i cnt = _mm_cvtsi32_si128(shift), k1 = _mm_cvtsi32_si128(k), k2 = _mm_cvtsi32_si128(2 * k);
    constexpr int kBlock = 1024;
    alignas(16) std::uint16_t idx[16];
    int x = 0;
    for (int block = 0; block + 16 <= cols; block += kBlock) {
        const int end = std::min(cols, block + kBlock) & ~15;
        for (x = block; x < end; x += 16) {
            __m128i ch[3];
            split_bgr16(sh, p + 3 * x, ch);
            for (int half = 0; half < 2; ++half) {
                __m128i w[3];
                for (int c = 0; c < 3; ++c) {
                    w[c] =
                        _mm_srl_epi16(half == 0 ? _mm_unpacklo_epi8(ch[c], zero) : _mm_unpackhi_epi8(ch[c], zero), cnt);
                }
                const __m128i i16 = _mm_or_si128(_mm_or_si128(_mm_sll_epi16(w[0], k2), _mm_sll_epi16(w[1], k1)), w[2]);
                _mm_store_si128(reinterpret_cast<__m128i *>(idx + 8 * half), i16);
            }
            for (int j = 0; j < 16; ++j)
                out[x + j] = table[idx[j]];
        }
        if (fov != nullptr) {
            for (int y = block; y < end; y += 16) {
                const __m128i f = _mm_loadu_si128(reinterpret_cast<const __m128i *>(fov + y));
                const __m128i o = _mm_loadu_si128(reinterpret_cast<const __m128i *>(out + y));
                _mm_storeu_si128(reinterpret_cast<__m128i *>(out + y), _mm_andnot_si128(_mm_cmpeq_epi8(f, zero), o));
            }
        }
    }
    return x; // pixels done; the caller finishes the tail
}
#endif

// Whether the 32 bytes at f are all zero.
bool zero32(const std::uint8_t *f) {
#if defined(__SSE2__)
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i *>(f));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i *>(f + 16));
    return _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_or_si128(a, b), _mm_setzero_si128())) == 0xFFFF;
#else
    std::uint64_t w[4];
    std::memcpy(w, f, sizeof w);
    return (w[0] | w[1] | w[2] | w[3]) == 0;
#endif
}

} // namespace

// 32, then 8 bytes at a time: most of a row's outside part is zero (the spans of a frame's 800 rows
// are found once per frame by each lookup).
std::pair<int, int> nonzero_span(const std::uint8_t *f, int cols) {
    auto word = [&](int x) {
        std::uint64_t w;
        std::memcpy(&w, f + x, sizeof w);
        return w;
    };
    int first = 0;
    while (first + 32 <= cols && zero32(f + first))
        first += 32;
    while (first + 8 <= cols && word(first) == 0)
        first += 8;
    while (first < cols && f[first] == 0)
        ++first;
    if (first == cols)
        return {cols, cols};
    int end = cols;
    while (end - 32 >= first && zero32(f + end - 32))
        end -= 32;
    while (end - 8 >= first && word(end - 8) == 0)
        end -= 8;
    while (f[end - 1] == 0)
        --end;
    return {first, end};
}

void Segmenter::segment_into(const cv::Mat &bgr, const cv::Mat &fov, cv::Mat &out) const {
    int rows = bgr.rows, cols = bgr.cols;
    // Without a field of view a continuous image is one long row; with one, each row is looked up only
    // between its first and last field-of-view pixel (the rest is 0 either way: the sheet fills about
    // 60% of the bundled frames).
    const bool flat = fov.empty() && bgr.isContinuous() && out.isContinuous();
    if (flat) {
        cols *= rows;
        rows = 1;
    }
    int k = 0;
    while ((1 << k) < bins_)
        ++k;
    for (int y = 0; y < rows; ++y) {
        const std::uint8_t *p = bgr.ptr<std::uint8_t>(y);
        const std::uint8_t *f = fov.empty() ? nullptr : fov.ptr<std::uint8_t>(y);
        std::uint8_t *o = out.ptr<std::uint8_t>(y);
        int from = 0, to = cols;
        if (f != nullptr) {
            std::tie(from, to) = nonzero_span(f, cols);
            std::memset(o, 0, static_cast<std::size_t>(from));
            std::memset(o + to, 0, static_cast<std::size_t>(cols - to));
            if (from == to)
                continue;
            p += 3 * from;
            f += from;
            o += from;
        }
        const int n = to - from;
        if (shift_ >= 0) {
            int done = 0;
#if defined(__x86_64__) || defined(__i386__)
            if (k <= 5 && __builtin_cpu_supports("ssse3"))
                done = row_shift_ssse3(p, f, o, n, table_.data(), shift_, k);
#endif
            row_shift(p + 3 * done, f == nullptr ? nullptr : f + done, o + done, n - done, table_.data(), shift_, k);
        } else {
            row_lut(p, f, o, n, table_.data(), lut_b_.data(), lut_g_.data(), lut_r_.data());
        }
    }
}

} // namespace brace::vision
