// The grasp search: exhaustive O(n_A^2 n_B) scoring of every feasible triple, and the pruned search
// (optional antipodal pre-filter, coarse pass, block coordinate ascent at full resolution; see brace/grasp.hpp).
#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cstring>
#include <cmath>
#include <optional>
#include <queue>
#include <tuple>
#include <unordered_map>
#include <utility>

#include "brace/grasp.hpp"

// The kernels over the support vectors are built for x86-64-v3 (AVX2 + FMA) too and picked at load
// time (GCC function multi-versioning); other compilers and targets get the portable build. The
// level, not a CPU name: "arch=haswell" dispatches on the CPU being a Haswell, so AMD never gets it.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define BRACE_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define BRACE_SIMD_CLONES
#endif

namespace brace::grasp {

namespace {

struct Cand {
    double s;
    int i, j, k;
};

bool better(const Cand &a, const Cand &b) {
    if (a.s != b.s)
        return a.s > b.s;
    return std::tie(a.i, a.j, a.k) < std::tie(b.i, b.j, b.k);
}

struct Worse {
    bool operator()(const Cand &a, const Cand &b) const { return better(a, b); } // min-heap on quality
};

// Keeps the best `cap` candidates seen.
class TopHeap {
public:
    explicit TopHeap(std::size_t cap) : cap_(cap) {}
    void push(const Cand &c) {
        if (h_.size() < cap_) {
            h_.push(c);
        } else if (better(c, h_.top())) {
            h_.pop();
            h_.push(c);
        }
    }
    std::vector<Cand> sorted() {
        std::vector<Cand> v;
        while (!h_.empty()) {
            v.push_back(h_.top());
            h_.pop();
        }
        std::sort(v.begin(), v.end(), better);
        return v;
    }

private:
    std::size_t cap_;
    std::priority_queue<Cand, std::vector<Cand>, Worse> h_;
};

// sum_v c[v] exp(-g q[v]) in float over arrays, in passes the compiler vectorises: 2^(t) = 2^n 2^f
// with n = round(t), 2^f by its Taylor series (relative error ~1e-7, float); t below -125 gives ~0.
BRACE_SIMD_CLONES
void weighted_exp_sum(const float *q, const float *c, std::size_t n, float g, float *t, std::int32_t *bits,
                      float *out_sum) {
    for (std::size_t v = 0; v < n; ++v) {
        const float x = -g * q[v] * 1.44269504f;
        t[v] = x < -125.0f ? -125.0f : x;
    }
    for (std::size_t v = 0; v < n; ++v) {
        const float r = t[v] - 0.5f;                    // round to nearest: n = floor(t + 0.5)
        std::int32_t ti = static_cast<std::int32_t>(r); // truncates towards 0 (r < 0)
        ti -= static_cast<float>(ti) > r ? 1 : 0;
        ti += 1;
        const float f = t[v] - static_cast<float>(ti); // in [-0.5, 0.5]
        // 2^f = e^(f ln 2) by its Taylor series to degree 7 (error < 1e-8 on [-0.5, 0.5]).
        float p = 1.525273380e-5f;
        p = p * f + 1.540353040e-4f;
        p = p * f + 1.333355815e-3f;
        p = p * f + 9.618129108e-3f;
        p = p * f + 5.550410866e-2f;
        p = p * f + 2.402265070e-1f;
        p = p * f + 6.931471806e-1f;
        p = p * f + 1.0f;
        t[v] = p * c[v];
        bits[v] = (ti + 127) << 23;
    }
    float scale[64];
    double acc = 0;
    for (std::size_t v0 = 0; v0 < n; v0 += 64) {
        const std::size_t m = std::min<std::size_t>(64, n - v0);
        std::memcpy(scale, bits + v0, m * sizeof(float));
        float part[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        std::size_t v = 0;
        for (; v + 8 <= m; v += 8) {
            for (int l = 0; l < 8; ++l)
                part[l] += t[v0 + v + static_cast<std::size_t>(l)] * scale[v + static_cast<std::size_t>(l)];
        }
        for (; v < m; ++v)
            part[0] += t[v0 + v] * scale[v];
        for (float pl : part)
            acc += pl;
    }
    *out_sum = static_cast<float>(acc);
}

// q[v] = from[v] + (x - s[v])^2 (from null: 0).
BRACE_SIMD_CLONES
void add_squared(const float *s, float x, const float *from, float *q, std::size_t n) {
    if (from) {
        for (std::size_t v = 0; v < n; ++v)
            q[v] = from[v] + (x - s[v]) * (x - s[v]);
    } else {
        for (std::size_t v = 0; v < n; ++v)
            q[v] = (x - s[v]) * (x - s[v]);
    }
}

// q[v] = base[v] + sum over the 5 features d of (x[d] - s[d][v])^2, in one pass.
BRACE_SIMD_CLONES
void add_squared5(const float *const *s, const float *x, const float *base, float *q, std::size_t n) {
    const float *s0 = s[0], *s1 = s[1], *s2 = s[2], *s3 = s[3], *s4 = s[4];
    const float x0 = x[0], x1 = x[1], x2 = x[2], x3 = x[3], x4 = x[4];
    for (std::size_t v = 0; v < n; ++v) {
        const float e0 = x0 - s0[v], e1 = x1 - s1[v], e2 = x2 - s2[v], e3 = x3 - s3[v], e4 = x4 - s4[v];
        q[v] = base[v] + e0 * e0 + e1 * e1 + e2 * e2 + e3 * e3 + e4 * e4;
    }
}

// Scaled-feature RBF scoring (support vectors in float, one array per feature, so the loop over
// support vectors vectorises). The squared distances over the features of the finger pair alone
// (feature_uses_third false: f1, f4, f7, f8, f10..f14) are summed once per pair (set_pair); score_k
// adds the features that depend on the third contact (f2, f3, f5, f6, f9 and f15) for one k.
class FastScorer {
public:
    FastScorer(const Scorer &sc, double max_opening, double rho)
        : fs_(sc.features), max_opening_(max_opening), rho_a_(rho) {
        const auto &rbf = sc.model->rbf();
        dim_ = feature_dim(fs_);
        const auto &s = sc.model->scaling();
        a_.assign(static_cast<std::size_t>(dim_), 0.0);
        b_.assign(static_cast<std::size_t>(dim_), 0.0);
        for (int d = 0; d < dim_ && d < static_cast<int>(s.min.size()); ++d) {
            const auto u = static_cast<std::size_t>(d);
            if (s.max[u] == s.min[u])
                continue;
            a_[u] = (s.upper - s.lower) / (s.max[u] - s.min[u]);
            b_[u] = s.lower - a_[u] * s.min[u];
        }
        gamma_ = static_cast<float>(rbf.gamma);
        rho_ = rbf.rho;
        for (int d = 0; d < dim_; ++d)
            (feature_uses_third(d) ? k_dims_ : pair_dims_).push_back(d);
        sv_.assign(static_cast<std::size_t>(dim_), {});
        for (std::size_t v = 0; v < rbf.sv.size(); ++v) {
            coef_.push_back(static_cast<float>(rbf.coef[v]));
            for (int d = 0; d < dim_; ++d) {
                const auto u = static_cast<std::size_t>(d);
                sv_[u].push_back(u < rbf.sv[v].size() ? static_cast<float>(rbf.sv[v][u]) : 0.0f);
            }
        }
        for (int d : k_dims_)
            k_sv_.push_back(sv_[static_cast<std::size_t>(d)].data());
        raw_.resize(static_cast<std::size_t>(dim_));
        qpair_.resize(coef_.size());
        zero_.assign(coef_.size(), 0.0f);
        q_.resize(coef_.size());
        t_.resize(coef_.size());
        bits_.resize(coef_.size());
    }
    // Fixes the fingers (i, j) for the following score_k calls.
    void set_pair(const Contour &a, int i, int j) {
        if (i == pair_i_ && j == pair_j_)
            return;
        pair_i_ = i;
        pair_j_ = j;
        finger_features(a, i, j, fs_, max_opening_, raw_.data());
        accumulate(pair_dims_, qpair_.data(), nullptr);
        if (fs_ == FeatureSet::Extended && rho_a_ > 0) {
            const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
            hull_.emplace(a.points[ui], a.points[uj], -a.normals[ui], -a.normals[uj], kFeatureMu, a.centroid, rho_a_);
        }
    }
    // The SVM decision value of fingers (set_pair) and the third contact at b[k].
    double score_k(const Contour &a, int i, int j, const Contour &b, int k) {
        third_features(a, i, j, b, k, fs_, raw_.data(), rho_a_, hull_ ? &*hull_ : nullptr);
        if (k_sv_.size() >= 5) {
            // The first five third-contact features in one pass, the rest (f15) one at a time.
            float x[5];
            for (std::size_t q = 0; q < 5; ++q) {
                const auto u = static_cast<std::size_t>(k_dims_[q]);
                x[q] = static_cast<float>(a_[u] * raw_[u] + b_[u]);
            }
            add_squared5(k_sv_.data(), x, qpair_.data(), q_.data(), coef_.size());
            for (std::size_t q = 5; q < k_dims_.size(); ++q) {
                const auto u = static_cast<std::size_t>(k_dims_[q]);
                add_squared(sv_[u].data(), static_cast<float>(a_[u] * raw_[u] + b_[u]), q_.data(), q_.data(),
                            coef_.size());
            }
        } else {
            accumulate(k_dims_, q_.data(), qpair_.data());
        }
        float acc = 0;
        weighted_exp_sum(q_.data(), coef_.data(), coef_.size(), gamma_, t_.data(), bits_.data(), &acc);
        return static_cast<double>(acc) - rho_;
    }

private:
    // q = base + sum over dims of (scaled x_d - sv_d)^2 (base null: 0), five features a pass (the
    // last padded with zeros, which add exactly 0).
    void accumulate(const std::vector<int> &dims, float *q, const float *base) {
        const std::size_t n = coef_.size();
        const float *from = base ? base : zero_.data();
        for (std::size_t d0 = 0; d0 < dims.size(); d0 += 5) {
            const float *s[5];
            float x[5];
            for (std::size_t e = 0; e < 5; ++e) {
                const bool pad = d0 + e >= dims.size();
                const auto u = pad ? 0 : static_cast<std::size_t>(dims[d0 + e]);
                s[e] = pad ? zero_.data() : sv_[u].data();
                x[e] = pad ? 0.0f : static_cast<float>(a_[u] * raw_[u] + b_[u]);
            }
            add_squared5(s, x, from, q, n);
            from = q;
        }
        if (dims.empty())
            std::copy(from, from + n, q);
    }

    FeatureSet fs_;
    double max_opening_;
    double rho_a_; // torque_scale of the fingers' contour (f15)
    int dim_ = 0;
    float gamma_ = 0;
    double rho_ = 0;
    std::vector<double> a_, b_, raw_;
    std::vector<int> pair_dims_, k_dims_;
    int pair_i_ = -1, pair_j_ = -1; // the pair qpair_ (and hull_, f15's hull of its fingers) holds
    std::optional<FingerHull> hull_;
    std::vector<std::vector<float>> sv_;
    std::vector<const float *> k_sv_; // sv_ of the k-dependent features
    std::vector<float> coef_, qpair_, q_, t_, zero_;
    std::vector<std::int32_t> bits_;
};

int circ_dist(int a, int b, int n) {
    const int d = std::abs(a - b) % n;
    return std::min(d, n - d);
}

int stride_for(const Contour &c, double spacing) {
    double len = 0;
    for (std::size_t i = 0; i < c.size(); ++i)
        len += (c.points[(i + 1) % c.size()] - c.points[i]).norm();
    const double ds = c.size() ? len / static_cast<double>(c.size()) : 1.0;
    return std::max(1, static_cast<int>(std::lround(spacing / std::max(ds, 1e-12))));
}

// The coarse pass's points among `idx` (indices of c, increasing): the first, then the next one when
// `spacing` of arc has passed or the normal has turned by `turn` rad since the last one taken, or
// after a gap in idx (denser around tips and corners, where the features change fast).
std::vector<int> coarse_points(const Contour &c, const std::vector<int> &idx, double spacing, double turn) {
    std::vector<int> out;
    double arc = 0, ang = 0;
    for (std::size_t q = 0; q < idx.size(); ++q) {
        const auto i = static_cast<std::size_t>(idx[q]);
        if (q > 0) {
            const auto h = static_cast<std::size_t>(idx[q - 1]);
            arc += (c.points[i] - c.points[h]).norm();
            ang += std::acos(std::clamp(c.normals[i].dot(c.normals[h]), -1.0, 1.0));
        }
        if (q == 0 || arc >= spacing - 1e-12 || ang >= turn || idx[q] != idx[q - 1] + 1) {
            out.push_back(idx[q]);
            arc = ang = 0;
        }
    }
    return out;
}

// Non-maximum suppression: keep candidates (best first) that differ from every kept one by more
// than (ra, ra, rb) in contour index.
std::vector<Cand> distinct(const std::vector<Cand> &sorted, int ra, int rb, int na, int nb, int keep) {
    std::vector<Cand> out;
    for (const auto &c : sorted) {
        bool near = false;
        for (const auto &o : out) {
            if (circ_dist(c.i, o.i, na) <= ra && circ_dist(c.j, o.j, na) <= ra && circ_dist(c.k, o.k, nb) <= rb) {
                near = true;
                break;
            }
        }
        if (!near)
            out.push_back(c);
        if (static_cast<int>(out.size()) >= keep)
            break;
    }
    return out;
}

} // namespace

bool pair_feasible(const SearchProblem &pb, int i, int j) {
    if (i == j)
        return false;
    const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
    if (!pb.finger_ok.empty() && (!pb.finger_ok[ui] || !pb.finger_ok[uj]))
        return false;
    const Eigen::Vector2d d = pb.a->points[uj] - pb.a->points[ui];
    const double w = d.norm();
    if (w < pb.limits.min_separation || w + 2 * pb.limits.clearance > pb.limits.max_opening)
        return false;
    // Closing the gripper pushes finger i along d and finger j along -d: both must press inwards.
    const double c = pb.limits.squeeze_cos * w;
    if (!(-pb.a->normals[ui].dot(d) >= c && pb.a->normals[uj].dot(d) >= c))
        return false;
    return !pb.yaw.on || hand_yaw_error(pb.yaw, pb.a->points[ui], pb.a->points[uj]) <= pb.yaw.tol ||
           hand_contacts(*pb.a, i, j, pb.yaw);
}

namespace {

// Where the line through m along unit a crosses the contour's edges next to point i, nearest to it.
std::optional<Eigen::Vector2d> line_crossing_near(const Contour &c, int i, const Eigen::Vector2d &m,
                                                  const Eigen::Vector2d &a) {
    const int n = static_cast<int>(c.size());
    auto cross = [](const Eigen::Vector2d &u, const Eigen::Vector2d &v) { return u.x() * v.y() - u.y() * v.x(); };
    const Eigen::Vector2d &pi = c.points[static_cast<std::size_t>(i)];
    std::optional<Eigen::Vector2d> best;
    for (int e : {i - 1, i}) {
        const Eigen::Vector2d &p0 = c.points[static_cast<std::size_t>((e % n + n) % n)];
        const Eigen::Vector2d &p1 = c.points[static_cast<std::size_t>(((e + 1) % n + n) % n)];
        const double den = cross(a, p1 - p0);
        if (std::abs(den) < 1e-15)
            continue;
        const double t = cross(a, m - p0) / den;
        if (t < 0 || t > 1)
            continue;
        const Eigen::Vector2d x = p0 + t * (p1 - p0);
        if (!best || (x - pi).norm() < (*best - pi).norm())
            best = x;
    }
    return best;
}

} // namespace

std::optional<std::array<Eigen::Vector2d, 2>> hand_contacts(const Contour &c, int i, int j, const HandYaw &yaw) {
    if (c.size() < 3)
        return std::nullopt;
    std::array<Eigen::Vector2d, 2> f{c.points[static_cast<std::size_t>(i)], c.points[static_cast<std::size_t>(j)]};
    // Twice: the axis depends on the midpoint, which the first crossing moves by under a sample.
    for (int pass = 0; pass < 2; ++pass) {
        const Eigen::Vector2d m = 0.5 * (f[0] + f[1]), r = m - yaw.base;
        if (r.norm() < 1e-9)
            return std::nullopt;
        const Eigen::Vector2d axis = Eigen::Rotation2Dd(yaw.axis_from_radial) * r.normalized();
        const auto c1 = line_crossing_near(c, i, m, axis), c2 = line_crossing_near(c, j, m, axis);
        if (!c1 || !c2)
            return std::nullopt;
        f = {*c1, *c2};
    }
    return f;
}

double hand_yaw_error(const HandYaw &yaw, const Eigen::Vector2d &p1, const Eigen::Vector2d &p2) {
    const Eigen::Vector2d r = 0.5 * (p1 + p2) - yaw.base, d = p2 - p1;
    if (r.norm() < 1e-9 || d.norm() < 1e-12)
        return M_PI / 2;
    const Eigen::Vector2d axis = Eigen::Rotation2Dd(yaw.axis_from_radial) * r.normalized();
    return std::acos(std::min(1.0, std::abs(axis.dot(d.normalized()))));
}

namespace {

// Whether the feasible finger pairs times the allowed third contacts are at most `limit` (stops
// counting as soon as they are not).
bool few_feasible(const SearchProblem &pb, std::uint64_t n_third, std::uint64_t limit) {
    const int na = static_cast<int>(pb.a->size());
    std::uint64_t triples = 0;
    for (int i = 0; i < na; ++i) {
        if (!pb.finger_ok.empty() && !pb.finger_ok[static_cast<std::size_t>(i)])
            continue;
        for (int j = 0; j < na; ++j) {
            if (pair_feasible(pb, i, j) && (triples += n_third) > limit)
                return false;
        }
    }
    return true;
}

// The third contacts the problem allows, in increasing order.
std::vector<int> allowed_thirds(const SearchProblem &pb) {
    std::vector<int> ks;
    for (int k = 0; k < static_cast<int>(pb.b->size()); ++k) {
        if (pb.third_ok.empty() || pb.third_ok[static_cast<std::size_t>(k)])
            ks.push_back(k);
    }
    return ks;
}

// Contour index i taken around a closed contour of n points.
int wrap(int i, int n) {
    return (i % n + n) % n;
}

// What the passes of one search share: the problem, the allowed third contacts, the scorer, the
// coarse strides and the counts.
struct Pass {
    Pass(const SearchProblem &p, const Scorer &sc, const SearchOptions &o, std::vector<int> thirds)
        : pb(p), opt(o), a(*p.a), b(*p.b), na(static_cast<int>(a.size())), nb(static_cast<int>(b.size())),
          ks(std::move(thirds)), fs(sc, p.limits.max_opening, torque_scale(a)), sa(stride_for(a, o.coarse_spacing)),
          sb(stride_for(b, o.coarse_spacing)), anti(-std::cos(o.antipodal_deg * M_PI / 180.0)) {}

    // A feasible finger pair that passes the pruned search's antipodal pre-filter.
    bool pair_ok(int i, int j) const {
        return pair_feasible(pb, i, j) &&
               a.normals[static_cast<std::size_t>(i)].dot(a.normals[static_cast<std::size_t>(j)]) <= anti;
    }

    // Fingers (i, j) scored with each third contact of `thirds` into heap.
    void score_pair(int i, int j, const std::vector<int> &thirds, TopHeap &heap) {
        fs.set_pair(a, i, j);
        for (int k : thirds) {
            ++st.scored;
            heap.push({fs.score_k(a, i, j, b, k), i, j, k});
        }
    }

    const SearchProblem &pb;
    const SearchOptions &opt;
    const Contour &a, &b;
    const int na, nb;
    const std::vector<int> ks; // the allowed third contacts
    FastScorer fs;
    const int sa, sb; // coarse strides of a and b (contour points)
    const double anti;
    SearchStats st;
};

// Every feasible triple scored: the best distinct ones.
std::vector<Cand> exhaustive(Pass &p) {
    TopHeap heap(4096);
    for (int i = 0; i < p.na; ++i) {
        for (int j = 0; j < p.na; ++j) {
            p.st.enumerated += static_cast<std::uint64_t>(p.nb);
            if (pair_feasible(p.pb, i, j))
                p.score_pair(i, j, p.ks, heap);
        }
    }
    return distinct(heap.sorted(), p.sa, p.sb, p.na, p.nb, p.opt.top);
}

// Coarse pass: finger points every coarse_spacing of arc or coarse_turn_deg of normal turn, the
// allowed third contacts every coarse_third_spacing or that turn (f15, the contact epsilon, changes
// fast where the normals do, so a uniform stride would skip the best basin at corners). Returns
// starting points in distinct basins: finger pairs more than seed_radius strides apart (the third
// contact does not count, the refinement optimises it over every allowed k).
std::vector<Cand> coarse_seeds(Pass &p) {
    TopHeap heap(4096);
    const double turn = p.opt.coarse_turn_deg * M_PI / 180.0;
    std::vector<int> all_a(static_cast<std::size_t>(p.na));
    for (int i = 0; i < p.na; ++i)
        all_a[static_cast<std::size_t>(i)] = i;
    const auto cpts = coarse_points(p.a, all_a, p.opt.coarse_spacing, turn);
    const auto cks = coarse_points(p.b, p.ks, p.opt.coarse_third_spacing, turn);
    for (int i : cpts) {
        for (int j : cpts) {
            p.st.enumerated += static_cast<std::uint64_t>(cks.size());
            if (p.pair_ok(i, j))
                p.score_pair(i, j, cks, heap);
        }
    }
    return distinct(heap.sorted(), p.opt.seed_radius * p.sa, p.nb, p.na, p.nb, p.opt.coarse_keep);
}

// Refinement at full resolution, block coordinate ascent from a coarse candidate: the best third
// contact over every allowed k for the current fingers, then the best finger pair over the whole
// (2 sa + 1)^2 window around them with that third contact (a window, not a step search, because
// the best pairs sit on the jagged edge of the feasible set: minimum separation, opening, squeeze),
// then the best joint move; re-centred until none moves. A triple is scored once.
class Ascent {
public:
    explicit Ascent(Pass &p) : p_(p) { seen_.reserve(8192); }

    Cand climb(Cand c) {
        for (int round = 0; round < 16; ++round) {
            const Cand centre = c;
            c = best_third(c);
            c = best_pair(c);
            c = best_joint(c);
            if (c.i == centre.i && c.j == centre.j && c.k == centre.k)
                break;
        }
        return c;
    }

private:
    Cand score(int i, int j, int k) {
        const std::uint64_t key =
            (static_cast<std::uint64_t>(i) * static_cast<std::uint64_t>(p_.na) + static_cast<std::uint64_t>(j)) *
                static_cast<std::uint64_t>(p_.nb) +
            static_cast<std::uint64_t>(k);
        ++p_.st.enumerated;
        if (auto it = seen_.find(key); it != seen_.end())
            return Cand{it->second, i, j, k};
        p_.fs.set_pair(p_.a, i, j);
        ++p_.st.scored;
        const Cand t{p_.fs.score_k(p_.a, i, j, p_.b, k), i, j, k};
        seen_.emplace(key, t.s);
        return t;
    }

    Cand best_third(Cand c) {
        for (int k : p_.ks) {
            const Cand t = score(c.i, c.j, k);
            if (better(t, c))
                c = t;
        }
        return c;
    }

    Cand best_pair(Cand c) {
        const Cand mid = c;
        for (int di = -p_.sa; di <= p_.sa; ++di) {
            const int i = wrap(mid.i + di, p_.na);
            for (int dj = -p_.sa; dj <= p_.sa; ++dj) {
                const int j = wrap(mid.j + dj, p_.na);
                if (!p_.pair_ok(i, j))
                    continue;
                const Cand t = score(i, j, mid.k);
                if (better(t, c))
                    c = t;
            }
        }
        return c;
    }

    // Fingers and third contact moved together (f15, the contact epsilon, couples them, so a step in
    // one alone can lose what a step in all three gains).
    Cand best_joint(Cand c) {
        const Cand mid = c;
        const int r = p_.opt.joint_radius;
        for (int di = -r; di <= r; ++di) {
            const int i = wrap(mid.i + di, p_.na);
            for (int dj = -r; dj <= r; ++dj) {
                const int j = wrap(mid.j + dj, p_.na);
                if (!p_.pair_ok(i, j))
                    continue;
                for (int dk = -r; dk <= r; ++dk) {
                    const int k = wrap(mid.k + dk, p_.nb);
                    if (!p_.pb.third_ok.empty() && !p_.pb.third_ok[static_cast<std::size_t>(k)])
                        continue;
                    const Cand t = score(i, j, k);
                    if (better(t, c))
                        c = t;
                }
            }
        }
        return c;
    }

    Pass &p_;
    std::unordered_map<std::uint64_t, double> seen_;
};

// The pruned search's best distinct candidates, or nullopt when nothing survives its pre-filters
// (the caller then scores every feasible triple, so the pruned search never misses a grasp the
// exhaustive one would return).
std::optional<std::vector<Cand>> pruned(Pass &p) {
    const auto coarse = coarse_seeds(p);
    if (coarse.empty())
        return std::nullopt;
    Ascent ascent(p);
    std::vector<Cand> local;
    for (const Cand &c : coarse)
        local.push_back(ascent.climb(c));
    std::sort(local.begin(), local.end(), better);
    local.erase(std::unique(local.begin(), local.end(),
                            [](const Cand &x, const Cand &y) { return x.i == y.i && x.j == y.j && x.k == y.k; }),
                local.end());
    return distinct(local, p.sa, p.sb, p.na, p.nb, p.opt.top);
}

} // namespace

std::vector<Grasp> search(const SearchProblem &pb, const Scorer &sc, const SearchOptions &opt, SearchStats *stats) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<Grasp> out;
    std::vector<int> ks = allowed_thirds(pb);
    if (pb.a->size() < 2 || ks.empty() || !sc.model) {
        if (stats)
            *stats = SearchStats{};
        return out;
    }
    Pass p(pb, sc, opt, std::move(ks));
    std::optional<std::vector<Cand>> best;
    // The constraints (hand yaw, reach, pads) may leave few finger pairs: scoring them all is then
    // the exhaustive result and cheaper than sampling a mostly infeasible contour.
    if (!opt.exhaustive && !few_feasible(pb, static_cast<std::uint64_t>(p.ks.size()), opt.few_triples))
        best = pruned(p);
    if (!best)
        best = exhaustive(p);
    for (const auto &c : *best) {
        out.push_back(
            Grasp{c.i, c.j, c.k, c.s,
                  (p.a.points[static_cast<std::size_t>(c.i)] - p.a.points[static_cast<std::size_t>(c.j)]).norm()});
    }
    p.st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (stats)
        *stats = p.st;
    return out;
}

} // namespace brace::grasp
