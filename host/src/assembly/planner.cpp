// The recursive 3-contact assembly planner (see brace/planner.hpp).
#include "brace/planner.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>

namespace brace::planner {

using assembly::Object;
using Eigen::Vector2d;

namespace {

std::string mm(double m) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f mm", m * 1000);
    return b;
}

// How far the waist turns (rad, shortest way) while the fingertip centre q goes from pose a to pose b.
double waist_turn(const Vector2d &base, const Pose2 &a, const Pose2 &b, const Vector2d &q) {
    const Vector2d ra = a.apply(q) - base, rb = b.apply(q) - base;
    return assembly::angle_diff(std::atan2(rb.y(), rb.x()), std::atan2(ra.y(), ra.x()));
}

std::string deg(double rad) {
    char b[32];
    std::snprintf(b, sizeof b, "%+.1f deg", rad * 180 / M_PI);
    return b;
}

using State = std::map<int, Pose2>;

enum class Mode { Push, Brace, Free };

struct Outcome {
    std::optional<Move> move;
    bool collides = false; // the final pose hits the obstacle
    bool unbraced = false; // no third contact touches the obstacle
    std::string why;
};

class Planner {
public:
    Planner(const Problem &pb, Result &res) : pb_(pb), sc_(*pb.scene), o_(pb.options), res_(res) {
        obstacle_ = sc_.object(sc_.obstacle);
        ins_ = sc_.object(sc_.spec.inserted);
        rec_ = sc_.object(sc_.spec.receiving);
    }

    bool ready(std::string *why) const {
        if (!obstacle_)
            return *why = "the obstacle " + std::to_string(sc_.obstacle) + " is not an object of the scene", false;
        if (!ins_ || !rec_)
            return *why = "the spec's inserted/receiving ids are not objects of the scene", false;
        if (ins_ == rec_ || ins_ == obstacle_ || rec_ == obstacle_)
            return *why = "inserted, receiving and obstacle must be three different objects", false;
        auto M = assembly::assembly_transform(sc_.spec);
        if (!M)
            return *why = M.error, false;
        M_ = *M;
        Vector2d mid = Vector2d::Zero();
        for (const auto &p : sc_.spec.pairs)
            mid += p.inserted;
        mid_ins_ = mid / static_cast<double>(sc_.spec.pairs.size());
        const Vector2d d = mid_ins_ - ins_->contour.centroid;
        if (d.norm() < 1e-6)
            return *why = "the inserted point pairs are at the object's centroid (no insertion axis)", false;
        dir_ins_ = d.normalized();
        // How far the inserted object reaches past its point pairs along the axis: the overlap (the
        // same at every pose).
        over_ = 0;
        for (const auto &p : ins_->contour.points)
            over_ = std::max(over_, (p - mid_ins_).dot(dir_ins_));
        return true;
    }

    bool assemble(State st, int depth, std::vector<Move> &moves, const std::string &ind) {
        std::vector<std::string> reasons;
        bool any_collision = false;
        for (int option = 0; option < 2; ++option) {
            const Object *mover = option == 0 ? ins_ : rec_;
            const Object *fixed = option == 0 ? rec_ : ins_;
            const auto [X1, dir, L] = target(st, mover, fixed);
            log(ind + "move " + mover->name + " into the final configuration against " + fixed->name);
            Outcome r = slide(st, mover->id, X1, dir, L, fixed->id, Mode::Push, "insert");
            if (r.move) {
                moves.push_back(*r.move);
                log(ind + "  ok: " + r.why);
                return true;
            }
            log(ind + "  " + r.why);
            reasons.push_back(mover->name + ": " + r.why);
            if (r.collides) {
                any_collision = true;
                log(ind + "  backtrack: try moving the other object");
                continue;
            }
            if (depth > 0 && insert_after_bracing(st, mover, fixed, dir, depth, moves, ind, reasons))
                return true;
        }
        if (depth > 0 && assemble_from_away(st, depth, any_collision, moves, ind, reasons))
            return true;
        last_reasons_ = reasons;
        return false;
    }

    const std::vector<std::string> &reasons() const { return last_reasons_; }

private:
    struct Target {
        Pose2 X1;
        Vector2d dir;
        double L;
    };

    // Bring the fixed object against the obstacle first (recursive), then insert: each braced
    // placement in turn until one works, whose moves are appended; the others add their reasons.
    bool insert_after_bracing(const State &st, const Object *mover, const Object *fixed, const Vector2d &dir, int depth,
                              std::vector<Move> &moves, const std::string &ind, std::vector<std::string> &reasons) {
        for (const BracedPlacement &bp : placements(st, mover, fixed, dir)) {
            const Pose2 &Xf = bp.X;
            State st2 = st;
            st2[fixed->id] = Xf;
            const auto [X1b, dirb, Lb] = target(st2, mover, fixed);
            if (assembly::penetration(poly(mover->id, X1b), obstacle_->polygon) > final_tol()) {
                log(ind + "  placement of " + fixed->name + " at " + pose_text(Xf) +
                    ": the assembled pair would hit the obstacle");
                continue;
            }
            log(ind + "  bring " + fixed->name + " against the obstacle at " + pose_text(Xf) + " (recursive, depth " +
                std::to_string(depth - 1) + ")");
            std::vector<Move> sub;
            std::string bwhy;
            if (!bring(st, fixed->id, Xf, bp.dir, depth - 1, sub, ind + "    ", &bwhy)) {
                reasons.push_back("bracing " + fixed->name + ": " + bwhy);
                continue;
            }
            Outcome r2 = slide(st2, mover->id, X1b, dirb, Lb, fixed->id, Mode::Push, "insert");
            if (r2.move) {
                moves.insert(moves.end(), sub.begin(), sub.end());
                moves.push_back(*r2.move);
                log(ind + "  ok: " + r2.why);
                return true;
            }
            log(ind + "  then " + mover->name + ": " + r2.why);
            reasons.push_back(mover->name + " after bracing " + fixed->name + ": " + r2.why);
        }
        return false;
    }

    // When neither object goes in: slide each one nearer the obstacle than away_distance straight away
    // from it, then plan again one level shallower from there.
    bool assemble_from_away(const State &st, int depth, bool any_collision, std::vector<Move> &moves,
                            const std::string &ind, std::vector<std::string> &reasons) {
        log(ind + "both objects failed" + std::string(any_collision ? " (collisions)" : "") +
            ": move both away from the obstacle first");
        State st2 = st;
        std::vector<Move> away;
        bool moved = false;
        for (const Object *ob : {ins_, rec_}) {
            if (distance_to_obstacle(poly(ob->id, st2[ob->id])) >= o_.away_distance)
                continue;
            const Vector2d c = st2[ob->id].apply(ob->contour.centroid);
            const Vector2d u = (c - obstacle_->contour.centroid).normalized();
            const Pose2 X = Pose2::translation(u * o_.away_distance) * st2[ob->id];
            Outcome r = slide(st2, ob->id, X, u, 0.0, obstacle_->id, Mode::Free, "away");
            if (!r.move) {
                log(ind + "  cannot move " + ob->name + " away: " + r.why);
                reasons.push_back(ob->name + " away from the obstacle: " + r.why);
                continue;
            }
            away.push_back(*r.move);
            st2[ob->id] = X;
            moved = true;
            log(ind + "  moved " + ob->name + " away by " + mm(o_.away_distance));
        }
        std::vector<Move> rest;
        if (!moved || !assemble(st2, depth - 1, rest, ind + "  "))
            return false;
        moves.insert(moves.end(), away.begin(), away.end());
        moves.insert(moves.end(), rest.begin(), rest.end());
        return true;
    }

    // The nearest distance from the obstacle to a point of P.
    double distance_to_obstacle(const std::vector<Vector2d> &P) const {
        double dist = 1e9;
        for (const auto &p : P)
            dist = std::min(dist, assembly::distance_to_polygon(obstacle_->polygon, p));
        return dist;
    }

    // The mover's final pose with `fixed` where it is, its insertion direction and pre-insertion leg.
    Target target(const State &st, const Object *mover, const Object *fixed) const {
        const Pose2 Xf = st.at(fixed->id);
        Pose2 X1;
        Vector2d dir;
        if (mover == ins_) {
            X1 = Xf * M_.inverse();
            dir = X1.rotate(dir_ins_);
        } else {
            X1 = Xf * M_;
            dir = -Xf.rotate(dir_ins_);
        }
        return {X1, dir, over_ + o_.pre_insert_margin};
    }

    std::vector<Vector2d> poly(int id, const Pose2 &X) const {
        return assembly::transformed(sc_.object(id)->polygon, X);
    }

    static std::string pose_text(const Pose2 &X) {
        char b[96];
        std::snprintf(b, sizeof b, "(%+.1f, %+.1f) mm, %+.3f rad", X.t.x() * 1000, X.t.y() * 1000, X.theta);
        return b;
    }

    void log(const std::string &s) { res_.trace.push_back(s); }

    // How deep a final pose may be in the obstacle: the swept check of the leg ending there must be
    // able to prove every pose before it within collision_tol.
    double final_tol() const { return o_.collision_tol - o_.sweep_resolution / 2; }

    Vector2d base_m() const { return pb_.placement.waist_table_m(); }
    bool turns() const { return pb_.arm->has_roll(); }

    // A hand with wrist rotate takes any finger line: no yaw constraint on its grasps.
    grasp::HandYaw hand_yaw() const {
        grasp::HandYaw y;
        y.on = !turns();
        y.base = base_m();
        y.axis_from_radial = pb_.arm->gripper.finger_axis;
        y.tol = o_.yaw_tol;
        return y;
    }

    // "" when sliding the fingertip centre q from pose a to b turns the waist as much as the object
    // turns (the hand cannot turn on its own), else why not.
    std::string turn_mismatch(const Pose2 &a, const Pose2 &b, const Vector2d &q) const {
        const Vector2d ra = a.apply(q) - base_m(), rb = b.apply(q) - base_m();
        if (ra.norm() < 1e-6 || rb.norm() < 1e-6)
            return "the fingertips would be on the waist axis";
        const double turn = assembly::angle_diff(b.theta, a.theta), waist = waist_turn(base_m(), a, b, q);
        if (std::abs(assembly::angle_diff(waist, turn)) <= o_.yaw_tol)
            return "";
        return "the slide turns the object " + deg(turn) + " but the waist " + deg(waist) +
               " (the hand cannot turn: a push without a turn must run along a line through the waist)";
    }

    // Where `fixed` may be braced for the push along dir (planner::braced_placements), those that
    // leave the assembly workable first.
    std::vector<BracedPlacement> placements(const State &st, const Object *mover, const Object *fixed,
                                            const Vector2d &dir) const {
        auto misses = [&](const Pose2 &Xf) {
            State st2 = st;
            st2[fixed->id] = Xf;
            return placement_misses(st, Xf, fixed, target(st2, mover, fixed), mover);
        };
        return braced_placements(*fixed, st.at(fixed->id), *obstacle_, dir, turns(), o_, misses);
    }

    // What a placement Xf of `fixed` leaves unworkable, counted: where the assembled pair is worked
    // on (the point pairs' midpoint, fixed's centroid, the mover's at the end and at the pre-insertion
    // pose) out of the hand's reach at the table or at approach height, and either object's
    // centroid crossing the obstacle on the straight way there.
    int placement_misses(const State &st, const Pose2 &Xf, const Object *fixed, const Target &t,
                         const Object *mover) const {
        std::string unused;
        const Pose2 pre = Pose2::translation(-t.L * t.dir) * t.X1;
        int n = 0;
        for (const Vector2d &p : {Xf.apply(pairs_mid(fixed)), Xf.apply(fixed->contour.centroid),
                                  t.X1.apply(mover->contour.centroid), pre.apply(mover->contour.centroid)}) {
            n += !reach(p, o_.motion.grasp_height, &unused) || !reach(p, o_.motion.approach_height, &unused);
        }
        const auto &O = obstacle_->polygon;
        const Vector2d cf = fixed->contour.centroid, cm = mover->contour.centroid;
        n += assembly::segment_crosses(O, st.at(fixed->id).apply(cf), Xf.apply(cf));
        n += assembly::segment_crosses(O, st.at(mover->id).apply(cm), pre.apply(cm));
        return n;
    }

    // The midpoint of an object's point pairs (its initial frame).
    Vector2d pairs_mid(const Object *ob) const {
        Vector2d mid = Vector2d::Zero();
        for (const auto &p : sc_.spec.pairs)
            mid += ob == ins_ ? p.inserted : p.receiving;
        return mid / static_cast<double>(sc_.spec.pairs.size());
    }

    // The recursive call: slide `id` to Xf (against the obstacle), its third contact on the obstacle.
    bool bring(const State &st, int id, const Pose2 &Xf, const Vector2d &dir, int depth, std::vector<Move> &out,
               const std::string &ind, std::string *why) {
        (void)depth; // the obstacle never moves: this recursion ends here
        Outcome r = slide(st, id, Xf, dir, o_.pre_insert_margin + 0.005, obstacle_->id, Mode::Brace, "brace");
        log(ind + (r.move ? "ok: " : "") + r.why);
        *why = r.why;
        if (!r.move)
            return false;
        out.push_back(*r.move);
        return true;
    }

    bool reach(const Vector2d &table_m, double z, std::string *why) const {
        const Vector2d a = pb_.placement.table_mm_to_arm_m(table_m * 1000.0);
        auto q = arm::ik_top_down(*pb_.arm, Eigen::Vector3d(a.x(), a.y(), z), pb_.arm->gripper.closed_at);
        if (!q)
            *why = q.error;
        return static_cast<bool>(q);
    }

    // Points of `c` whose finger pad (a disc of the finger width beside the contact) is clear of `polys`.
    std::vector<char> pads_clear(const grasp::Contour &c, const std::vector<std::vector<Vector2d>> &polys,
                                 const Pose2 &also) const {
        const double r = o_.fingers.finger_width / 2;
        // A pad centre r or more outside a polygon's bounding box is outside it and r or more away.
        std::vector<Eigen::AlignedBox2d> boxes;
        for (const auto &P : polys) {
            Eigen::AlignedBox2d bx;
            for (const auto &p : P)
                bx.extend(p);
            boxes.push_back(bx);
        }
        std::vector<char> ok(c.size(), 1);
        for (std::size_t i = 0; i < c.size(); ++i) {
            const Vector2d centre = c.points[i] + c.normals[i] * (r + 0.0005);
            for (const Vector2d &pc : {centre, also.apply(centre)}) {
                for (std::size_t q = 0; q < polys.size() && ok[i]; ++q) {
                    if (boxes[q].exteriorDistance(pc) >= r)
                        continue;
                    const auto &P = polys[q];
                    if (assembly::point_in_polygon(P, pc) || assembly::distance_to_polygon(P, pc) < r)
                        ok[i] = 0;
                }
            }
        }
        return ok;
    }

    // One slide: object `id` from X0 to X1 along dir after a pre-insertion leg L, the third contact
    // on `other` (the obstacle or the other object).
    struct Slide {
        int id, other;
        Pose2 X0, X1;
        Pose2 back; // end pose -> start pose
        Vector2d dir;
        double L;
        Mode mode;
        const char *purpose;
    };

    // What a slide's grasps are searched on: the mover at its end pose (A), the other object where it
    // is (B). The problem points at both, so it stays where it is built.
    struct SlideGrasps {
        grasp::Contour A, B;
        grasp::SearchProblem sp;
        SlideGrasps(grasp::Contour a, grasp::Contour b) : A(std::move(a)), B(std::move(b)) {
            sp.a = &A;
            sp.b = &B;
        }
        SlideGrasps(const SlideGrasps &) = delete;
        SlideGrasps &operator=(const SlideGrasps &) = delete;
    };

    Outcome slide(const State &st, int id, const Pose2 &X1, const Vector2d &dir, double L, int other, Mode mode,
                  const char *purpose) {
        Outcome out;
        const Pose2 X0 = st.at(id);
        const Slide s{id, other, X0, X1, X0 * X1.inverse(), dir, L, mode, purpose};
        const auto P1 = poly(id, X1);
        const double pen = assembly::penetration(P1, obstacle_->polygon);
        if (pen > final_tol()) {
            out.collides = true;
            out.why = "its final pose penetrates the obstacle by " + mm(pen);
            return out;
        }
        const Pose2 Xo = other == obstacle_->id ? Pose2{} : st.at(other);
        SlideGrasps g(assembly::transformed(sc_.object(id)->contour, X1),
                      assembly::transformed(sc_.object(other)->contour, Xo));
        g.sp.limits = o_.fingers;
        g.sp.yaw = hand_yaw(); // at the end pose; the start is checked per grasp in held_slide
        g.sp.finger_ok = usable_fingers(s, g.A, Xo);
        std::vector<grasp::Grasp> grasps;
        if (mode == Mode::Free) {
            grasps = pair_grasps(g.sp);
        } else {
            g.sp.third_ok = third_contacts(s, g.B, P1);
            if (std::count(g.sp.third_ok.begin(), g.sp.third_ok.end(), 1) == 0) {
                out.unbraced = true;
                out.why = mode == Mode::Brace
                              ? "no contact with the obstacle face opposing the push"
                              : sc_.object(other)->name +
                                    " does not touch the obstacle where the push presses it (no viable third contact)";
                return out;
            }
            grasps = ranked_grasps(g);
        }
        if (grasps.empty()) {
            out.why = "no feasible grasp (finger opening <= " + mm(o_.fingers.max_opening) +
                      ", pads clear of the obstacle" + (mode == Mode::Free ? "" : ", viable third contact") + ")";
            return out;
        }
        return first_workable(s, g, grasps);
    }

    // Points of A (the mover at its end pose) for a finger: the pad clear of the obstacle and the
    // other object at the end and at the start, and where the hand reaches it: at the start and the
    // end from above (the approach and the retreat) and at the table, and at the nearest
    // pre-insertion pose.
    std::vector<char> usable_fingers(const Slide &s, const grasp::Contour &A, const Pose2 &Xo) const {
        std::vector<std::vector<Vector2d>> blockers{obstacle_->polygon};
        if (s.other != obstacle_->id)
            blockers.push_back(poly(s.other, Xo));
        std::vector<char> ok = pads_clear(A, blockers, s.back);
        const Pose2 pre_near = Pose2::translation(-std::max(0.0, s.L) * s.dir);
        for (std::size_t i = 0; i < A.size(); ++i) {
            std::string unused;
            const Vector2d end = A.points[i], start = s.back.apply(end);
            for (const auto &[p, z] : {std::pair{end, o_.motion.grasp_height},
                                       {end, o_.motion.approach_height},
                                       {start, o_.motion.grasp_height},
                                       {start, o_.motion.approach_height},
                                       {pre_near.apply(end), o_.motion.grasp_height}}) {
                if (ok[i] && !reach(p, z, &unused))
                    ok[i] = 0;
            }
        }
        return ok;
    }

    // The third contacts allowed on B: bracing, on the obstacle, touching the mover's final outline
    // P1 and facing against the push; pushing, where the obstacle holds the other object.
    std::vector<char> third_contacts(const Slide &s, const grasp::Contour &B, const std::vector<Vector2d> &P1) const {
        if (s.mode == Mode::Push)
            return braced_contacts(B, obstacle_->polygon, s.dir, o_);
        std::vector<char> ok(B.size(), 0);
        for (std::size_t k = 0; k < B.size(); ++k) {
            ok[k] = B.normals[k].dot(s.dir) <= -o_.brace_cos &&
                    assembly::distance_to_polygon(P1, B.points[k]) <= o_.contact_tol;
        }
        return ok;
    }

    // The SVM-ranked 3-contact grasps, counted in the plan's statistics with the best of them.
    std::vector<grasp::Grasp> ranked_grasps(const SlideGrasps &g) {
        grasp::SearchStats ss;
        std::vector<grasp::Grasp> grasps = grasp::search(g.sp, pb_.scorer, o_.search, &ss);
        res_.stats.search.enumerated += ss.enumerated;
        res_.stats.search.scored += ss.scored;
        res_.stats.search.bounds += ss.bounds;
        res_.stats.search.seconds += ss.seconds;
        ++res_.stats.searches;
        if (!grasps.empty()) {
            // A fingerprint of the search's inputs, so that two runs can be compared search by search.
            double key = static_cast<double>(std::count(g.sp.third_ok.begin(), g.sp.third_ok.end(), 1));
            for (const auto &p : g.A.points)
                key += p.x() + 3 * p.y();
            for (const auto &p : g.B.points)
                key += 5 * p.x() + 7 * p.y();
            res_.stats.best_per_search.push_back(grasps.front());
            res_.stats.search_keys.push_back(key);
        }
        return grasps;
    }

    // The slide with the best-ranked grasp that the hand can hold through it, or why none works.
    Outcome first_workable(const Slide &s, const SlideGrasps &g, const std::vector<grasp::Grasp> &grasps) const {
        Outcome out;
        std::vector<std::string> fails;
        int rank = 0;
        for (const auto &gr : grasps) {
            ++rank;
            std::string why;
            std::optional<Move> m = held_slide(s, g, gr, &why);
            if (!m) {
                char b[48];
                std::snprintf(b, sizeof b, "grasp #%d (score %.2f): ", rank, gr.score);
                fails.push_back(b + why);
                continue;
            }
            char b[160];
            std::snprintf(b, sizeof b, "%s %s with grasp #%d (score %.2f, fingers %.1f mm apart)", s.purpose,
                          sc_.object(s.id)->name.c_str(), rank, gr.score, gr.width * 1000);
            out.why = b;
            if (!fails.empty())
                out.why += "; before it " + first_of(fails);
            out.move = m;
            return out;
        }
        out.why = "no grasp of " + std::to_string(grasps.size()) + " works: " + first_of(fails);
        return out;
    }

    // The first reason, and how many more there are.
    static std::string first_of(const std::vector<std::string> &fails) {
        return fails.front() + (fails.size() > 1 ? " (and " + std::to_string(fails.size() - 1) + " more)" : "");
    }

    // The move with grasp gr when the hand can turn to it, slide it along a workable path and reach it
    // from above at the start and the end; else nullopt and why not.
    std::optional<Move> held_slide(const Slide &s, const SlideGrasps &g, const grasp::Grasp &gr,
                                   std::string *why) const {
        // A hand that cannot turn touches where its closing line crosses the contour, not at the samples.
        std::array<Vector2d, 2> f{g.A.points[static_cast<std::size_t>(gr.i)],
                                  g.A.points[static_cast<std::size_t>(gr.j)]};
        if (g.sp.yaw.on && grasp::hand_yaw_error(g.sp.yaw, f[0], f[1]) > 1e-9) {
            if (auto c = grasp::hand_contacts(g.A, gr.i, gr.j, g.sp.yaw))
                f = *c;
        }
        const Vector2d f1 = s.back.apply(f[0]), f2 = s.back.apply(f[1]);
        const Vector2d mid0 = 0.5 * (f1 + f2);
        const Vector2d q = s.X0.inverse().apply(mid0); // the fingertip centre on the object
        std::vector<Pose2> path;
        bool ok = false;
        if (const double e = grasp::hand_yaw_error(g.sp.yaw, f1, f2); g.sp.yaw.on && e > o_.yaw_tol)
            *why = "the hand cannot turn to it: its finger line is " + deg(e) + " off the fingers' closing axis there";
        else
            ok = slide_path(s, q, &path, why);
        if (ok && !reach(mid0, o_.motion.approach_height, why))
            ok = false;
        if (ok && !reach(s.X1.apply(q), o_.motion.approach_height, why))
            ok = false;
        if (!ok)
            return std::nullopt;
        Move m;
        m.object = s.id;
        m.purpose = s.purpose;
        m.from = s.X0;
        m.to = s.X1;
        m.path = path;
        m.finger1 = f1;
        m.finger2 = f2;
        m.width = (f2 - f1).norm();
        m.score = gr.score;
        if (s.mode != Mode::Free) {
            m.third_object = s.other;
            m.third = g.B.points[static_cast<std::size_t>(gr.k)];
        }
        if (turns() && !roll_follows(m, why))
            return std::nullopt;
        return m;
    }

    // Whether the roll can follow the held object's turns through the whole move (every waypoint's
    // IK, the roll continuous), else why not.
    bool roll_follows(const Move &m, std::string *why) const {
        const double grip = pb_.arm->gripper.closed_at;
        auto q = move_joints(pb_, move_waypoints(pb_, m, grip, grip));
        if (!q)
            *why = q.error;
        return static_cast<bool>(q);
    }

    // The slide of the object held at q: start -> pre-insertion pose -> final pose along dir, the
    // pre-insertion pose tried L, L + 40 mm and L + 80 mm before the end; with a hand that turns, a
    // start leg that would cross the obstacle may detour through a pose 40 or 80 mm beside the
    // pre-insertion pose (across the push). Its poses after the start into *path, or false and why
    // no pre-insertion pose works.
    bool slide_path(const Slide &s, const Vector2d &q, std::vector<Pose2> *path, std::string *why) const {
        std::vector<Vector2d> detours{Vector2d::Zero()};
        if (turns() && s.L > 0) {
            const Vector2d side(-s.dir.y(), s.dir.x());
            for (double d : {0.04, 0.08}) {
                detours.push_back(d * side);
                detours.push_back(-d * side);
            }
        }
        for (double extra : {0.0, 0.04, 0.08}) {
            if (s.L <= 0 && extra > 0)
                break;
            const Pose2 pre = Pose2::translation(-(s.L + extra) * s.dir) * s.X1;
            for (const Vector2d &off : detours) {
                std::vector<Pose2> ends; // the end pose of each leg
                if (off.norm() > 0)
                    ends.push_back(Pose2::translation(off) * pre);
                if (s.L > 0 && (pre.t - s.X0.t).norm() > 1e-4)
                    ends.push_back(pre);
                ends.push_back(s.X1);
                if (legs_clear(s, q, ends, why)) {
                    *path = ends;
                    return true;
                }
            }
        }
        return false;
    }

    // leg_clear for each leg from the start through `ends`, the last one the final leg.
    bool legs_clear(const Slide &s, const Vector2d &q, const std::vector<Pose2> &ends, std::string *why) const {
        const int n = std::max(2, o_.path_samples);
        Pose2 a = s.X0;
        for (std::size_t i = 0; i < ends.size(); ++i) {
            if (!leg_clear(s.id, a, ends[i], q, n, why))
                return false;
            a = ends[i];
        }
        return true;
    }

    // Whether the object held at q slides from a to b with the waist turning as it turns, reachable at
    // each of n samples and, at every pose (sweep_check), at most collision_tol deep in the obstacle;
    // else why not.
    bool leg_clear(int id, const Pose2 &a, const Pose2 &b, const Vector2d &q, int n, std::string *why) const {
        *why = turns() ? "" : turn_mismatch(a, b, q);
        if (!why->empty())
            return false;
        const Leg leg{a, b, q, base_m(), turns()};
        for (int s = 1; s <= n; ++s) {
            if (!reach(leg.at(static_cast<double>(s) / n).apply(q), o_.motion.grasp_height, why))
                return false;
        }
        const SweepCheck sw =
            sweep_check(leg, sc_.object(id)->polygon, obstacle_->polygon, o_.collision_tol, o_.sweep_resolution, n);
        if (!sw.clear) {
            *why = "the slide passes through the obstacle (" + mm(sw.depth) + " deep)";
            return false;
        }
        return true;
    }

    // Two-finger grasps for moves without a third contact: most antipodal pairs first, near the centroid.
    std::vector<grasp::Grasp> pair_grasps(const grasp::SearchProblem &sp) const {
        const auto &A = *sp.a;
        const int n = static_cast<int>(A.size());
        const double size = std::max(1e-3, [&] {
            double r = 0;
            for (const auto &p : A.points)
                r = std::max(r, (p - A.centroid).norm());
            return r;
        }());
        std::vector<grasp::Grasp> all;
        for (int i = 0; i < n; ++i) {
            for (int j = i + 1; j < n; ++j) {
                if (!grasp::pair_feasible(sp, i, j))
                    continue;
                const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
                const double anti = -A.normals[ui].dot(A.normals[uj]);
                const double off = (0.5 * (A.points[ui] + A.points[uj]) - A.centroid).norm() / size;
                all.push_back({i, j, -1, anti - 0.5 * off, (A.points[ui] - A.points[uj]).norm()});
            }
        }
        std::stable_sort(all.begin(), all.end(),
                         [](const grasp::Grasp &a, const grasp::Grasp &b) { return a.score > b.score; });
        if (all.size() > 8)
            all.resize(8);
        return all;
    }

    const Problem &pb_;
    const assembly::Scene &sc_;
    const Options &o_;
    Result &res_;
    const Object *obstacle_ = nullptr, *ins_ = nullptr, *rec_ = nullptr;
    mutable Pose2 M_;
    mutable Vector2d mid_ins_ = Vector2d::Zero(), dir_ins_ = Vector2d::UnitX();
    mutable double over_ = 0; // m, the inserted object's reach past its point pairs
    std::vector<std::string> last_reasons_;
};

} // namespace

std::vector<char> braced_contacts(const grasp::Contour &b, const std::vector<Vector2d> &obstacle, const Vector2d &dir,
                                  const Options &o) {
    std::vector<char> ok(b.size(), 0);
    for (std::size_t k = 0; k < b.size(); ++k) {
        ok[k] = b.normals[k].dot(dir) >= o.brace_cos &&
                assembly::distance_to_polygon(obstacle, b.points[k]) <= o.contact_tol;
    }
    return ok;
}

Pose2 Leg::at(double u) const {
    if (u >= 1)
        return b;
    const double turn = assembly::angle_diff(b.theta, a.theta);
    const Vector2d pa = a.apply(q), pb = b.apply(q);
    Vector2d held = pa + u * (pb - pa);
    if (!turns) {
        const Vector2d ra = pa - base, rb = pb - base;
        const double r = ra.norm() + u * (rb.norm() - ra.norm());
        const double phi = std::atan2(ra.y(), ra.x()) + u * waist_turn(base, a, b, q);
        held = base + r * Vector2d(std::cos(phi), std::sin(phi));
    }
    Pose2 X;
    X.theta = a.theta + u * turn;
    X.t = held - Eigen::Rotation2Dd(X.theta) * q;
    return X;
}

double Leg::speed(const std::vector<Vector2d> &poly) const {
    const Vector2d pa = a.apply(q), pb = b.apply(q);
    double held = (pb - pa).norm();
    if (!turns) {
        const Vector2d ra = pa - base, rb = pb - base;
        held = std::abs(rb.norm() - ra.norm()) + std::abs(waist_turn(base, a, b, q)) * std::max(ra.norm(), rb.norm());
    }
    double arm = 0; // the farthest point of poly from the held point
    for (const auto &p : poly)
        arm = std::max(arm, (p - q).norm());
    return held + std::abs(assembly::angle_diff(b.theta, a.theta)) * arm;
}

namespace {

// A lower bound of the signed gap (exact when the bounding boxes meet: their distance otherwise).
double gap_bound(const std::vector<Vector2d> &P, const std::vector<Vector2d> &O, const Eigen::AlignedBox2d &ob) {
    Eigen::AlignedBox2d pb;
    for (const auto &p : P)
        pb.extend(p);
    const double apart = pb.intersects(ob) ? 0.0 : pb.exteriorDistance(ob);
    return apart > 0 ? apart : assembly::signed_gap(P, O);
}

} // namespace

SweepCheck sweep_check(const Leg &leg, const std::vector<Vector2d> &poly, const std::vector<Vector2d> &obstacle,
                       double tol, double resolution, int samples) {
    SweepCheck out;
    Eigen::AlignedBox2d ob;
    for (const auto &p : obstacle)
        ob.extend(p);
    const double V = leg.speed(poly);
    auto gap = [&](double u) {
        const std::vector<Vector2d> P = assembly::transformed(poly, leg.at(u));
        ++out.evaluations;
        const double g = gap_bound(P, obstacle, ob);
        if (-g > out.depth)
            out.depth = -g, out.u = u;
        return g;
    };
    const int n = std::max(1, samples);
    struct Piece {
        double u0, u1, g0, g1;
    };
    std::vector<Piece> todo;
    double g_prev = gap(0);
    for (int s = 1; s <= n; ++s) {
        const double u = static_cast<double>(s) / n, g = gap(u);
        todo.push_back({static_cast<double>(s - 1) / n, u, g_prev, g});
        g_prev = g;
    }
    while (!todo.empty()) {
        const Piece pc = todo.back();
        todo.pop_back();
        const double travel = V * (pc.u1 - pc.u0);
        if (-pc.g0 > tol || -pc.g1 > tol || ((-pc.g0 - pc.g1 + travel) / 2 > tol && travel <= resolution)) {
            out.clear = false;
            return out;
        }
        if ((-pc.g0 - pc.g1 + travel) / 2 <= tol)
            continue;
        const double um = 0.5 * (pc.u0 + pc.u1), gm = gap(um);
        todo.push_back({um, pc.u1, gm, pc.g1});
        todo.push_back({pc.u0, um, pc.g0, gm});
    }
    return out;
}

std::vector<Pose2> waist_slide(const Vector2d &base, const Pose2 &a, const Pose2 &b, const Vector2d &q, int n) {
    n = std::max(1, n);
    const Leg leg{a, b, q, base, false};
    std::vector<Pose2> out;
    for (int s = 1; s <= n; ++s)
        out.push_back(leg.at(static_cast<double>(s) / n));
    return out;
}

std::vector<Pose2> pose_slide(const Pose2 &a, const Pose2 &b, const Vector2d &q, int n) {
    n = std::max(1, n);
    const Leg leg{a, b, q, Vector2d::Zero(), true};
    std::vector<Pose2> out;
    for (int s = 1; s <= n; ++s)
        out.push_back(leg.at(static_cast<double>(s) / n));
    return out;
}

std::vector<HandPose> hand_poses(const Vector2d &base, const Move &m, double step, bool turns) {
    const Vector2d mid0 = 0.5 * (m.finger1 + m.finger2), q = m.from.inverse().apply(mid0);
    const Vector2d line = m.finger2 - m.finger1;
    const double yaw0 = std::atan2(line.y(), line.x());
    std::vector<HandPose> way{{mid0, yaw0}};
    Pose2 prev = m.from;
    for (const auto &P : m.path) {
        const Vector2d a = prev.apply(q), b = P.apply(q);
        // The held point's travel: straight, or on its arc about the waist (also a bound for the turn).
        const double arc = std::max((b - a).norm(), std::abs(assembly::angle_diff(P.theta, prev.theta)) *
                                                        std::max((a - base).norm(), (b - base).norm()));
        const int n = std::max(1, static_cast<int>(std::ceil(arc / step)));
        for (const auto &X : turns ? pose_slide(prev, P, q, n) : waist_slide(base, prev, P, q, n))
            way.push_back({X.apply(q), yaw0 + (X.theta - m.from.theta)});
        prev = P;
    }
    return way;
}

std::vector<Vector2d> hand_path(const Vector2d &base, const Move &m, double step) {
    std::vector<Vector2d> out;
    for (const auto &h : hand_poses(base, m, step, false))
        out.push_back(h.p);
    return out;
}

Result plan(const Problem &pb) {
    const auto t0 = std::chrono::steady_clock::now();
    Result res;
    Planner p(pb, res);
    std::string why;
    if (!p.ready(&why)) {
        res.failure = why;
    } else {
        State st;
        for (const auto &o : pb.scene->objects)
            st[o.id] = Pose2{};
        res.ok = p.assemble(st, pb.options.max_depth, res.moves, "");
        if (!res.ok) {
            res.failure = "no plan within depth " + std::to_string(pb.options.max_depth) + ":";
            for (const auto &r : p.reasons())
                res.failure += " [" + r + "]";
        }
    }
    res.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return res;
}

} // namespace brace::planner
