// make_person(), scan_variation(), person_vertices(): the population model of person.h.
#include "facestation/sim/person.h"

#include <algorithm>
#include <cmath>

#include "facestation/core/error.h"
#include "facestation/sim/random.h"

namespace facestation::sim {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Stream tags for derive_seed(): one per independent use of a person's seed.
enum : std::uint64_t { kTagIdentity = 1, kTagAppearance, kTagStyle, kTagScan };

Eigen::Vector3d narrow_face_extent(const Positions& V) {
    const auto block = V.middleRows(processing::FaceModel::kNarrowFaceVertices.begin,
                                    processing::FaceModel::kNarrowFaceVertices.size());
    return (block.colwise().maxCoeff() - block.colwise().minCoeff()).transpose();
}

int shape_index(const processing::FaceModel& model, const std::string& name) {
    const auto i = model.expression_index(name);
    if (!i) throw_error(ErrorCode::kInternal, "face model has no expression shape " + name);
    return *i;
}

// Adds a recipe term to weights: sided shapes get (1 + balance) on the left, (1 - balance) on the right.
void add_term(const processing::FaceModel& model, Eigen::VectorXd& w, std::string_view shape, bool sided,
              double weight, double balance) {
    if (sided) {
        w(shape_index(model, std::string(shape) + "_L")) += weight * (1.0 + balance);
        w(shape_index(model, std::string(shape) + "_R")) += weight * (1.0 - balance);
    } else {
        w(shape_index(model, std::string(shape))) += weight;
    }
}

Appearance draw_appearance(Random& r) {
    Appearance a;
    // Skin from light to dark along a realistic line in linear RGB; the 690 nm reflectance falls much
    // less than the visible colour does (melanin absorbs little in the deep red).
    const double t = r.uniform();
    const Eigen::Vector3d light(0.80, 0.56, 0.45), dark(0.17, 0.085, 0.05);
    a.skin = (1 - t) * light + t * dark;
    a.skin.x() *= r.uniform(0.95, 1.05);
    a.skin.z() *= r.uniform(0.9, 1.1);
    a.skin_laser = 0.58 - 0.28 * t;
    const double h = r.uniform();
    if (h < 0.65) { a.hair = {0.02, 0.015, 0.01}; a.hair_laser = 0.035; }
    else if (h < 0.9) { a.hair = {0.07, 0.045, 0.025}; a.hair_laser = 0.06; }
    else { a.hair = {0.35, 0.24, 0.12}; a.hair_laser = 0.30; }
    const double e = r.uniform();
    if (e < 0.55) { a.iris = {0.05, 0.025, 0.012}; }
    else if (e < 0.75) { a.iris = {0.11, 0.075, 0.03}; }
    else { a.iris = {0.09, 0.13, 0.19}; }
    a.iris_laser = std::max(0.03, 1.2 * a.iris.x());
    a.lip_strength = r.uniform(0.4, 0.9);
    a.brow_thickness_mm = r.uniform(4.0, 7.0);
    a.brow_density = r.uniform(0.75, 1.0);
    a.hairline_mm = r.uniform(8.0, 28.0);
    a.moles = 2 + r.index(7);
    a.texture_seed = r.bits();
    return a;
}

}  // namespace

Eigen::Vector3d head_pivot(const processing::FaceModel& model) {
    const Eigen::Vector3d nose = model.neutral.row(4857).transpose();  // nose tip (ICT face model)
    return {0.0, nose.y() - 40.0, nose.z() - 110.0};
}

Person make_person(const processing::FaceModel& model, std::uint64_t seed, const PersonOptions& o) {
    if (o.identity_sigma < 0 || o.intensity_sigma < 0 || o.term_jitter_sigma < 0 || o.balance_sigma < 0 ||
        o.extra_shape_max < 0 || o.field_amplitude < 0 || o.micro_sigma < 0 || o.field_modes < 0 ||
        !(o.field_wavelength_mm > 0))
        throw_error(ErrorCode::kInvalidArgument, "person options: sigmas and amplitudes must be >= 0, wavelength > 0");
    Person p;
    p.seed = seed;
    p.id = "p" + std::to_string(seed);
    {
        Random r(derive_seed(seed, kTagIdentity));
        p.identity_weights.resize(model.identity_count());
        for (Eigen::Index i = 0; i < p.identity_weights.size(); ++i) p.identity_weights(i) = o.identity_sigma * r.normal();
    }
    {
        Random r(derive_seed(seed, kTagAppearance));
        p.appearance = draw_appearance(r);
    }
    Random r(derive_seed(seed, kTagStyle));
    ExpressionStyle& s = p.style;
    const Positions id_neutral = model.evaluate(p.identity_weights, Eigen::VectorXd(), processing::FaceModel::kNarrowFaceVertices);
    const Positions mean_neutral = model.neutral.middleRows(0, processing::FaceModel::kNarrowFaceVertices.end);
    s.axis_scale = narrow_face_extent(id_neutral).cwiseQuotient(narrow_face_extent(mean_neutral));
    s.balance_bias = r.normal(0.0, o.balance_sigma);
    s.field_wavelength_mm = o.field_wavelength_mm;
    for (int k = 0; k < o.field_modes; ++k) {
        FieldMode m;
        m.wave = Eigen::Vector3d(r.normal(), r.normal(), r.normal()).normalized();
        m.phase = r.uniform(0.0, 2.0 * kPi);
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) m.M(i, j) = r.normal(0.0, o.field_amplitude / std::sqrt(std::max(1, o.field_modes)));
        s.field.push_back(m);
    }
    // Extra shapes a person may mix into an expression: their own habit, not part of the prototype.
    static constexpr std::array<std::string_view, 8> kExtras{"mouthDimple", "eyeSquint", "mouthUpperUp", "mouthPress",
                                                             "cheekSquint", "noseSneer", "browDown", "mouthStretch"};
    for (Pose pose : kAllPoses) {
        const auto pi = seed_index(pose);
        Eigen::VectorXd w = Eigen::VectorXd::Zero(model.expression_count());
        const double balance = s.balance_bias + r.normal(0.0, o.balance_sigma * 0.5);
        s.pose_balance[pi] = balance;
        if (pose != Pose::kNeutral) {
            const double intensity = std::clamp(r.normal(1.0, o.intensity_sigma), 0.6, 1.4);
            for (const RecipeTerm& t : recipe(pose)) {
                const double jitter = std::clamp(r.normal(1.0, o.term_jitter_sigma), 0.5, 1.5);
                // Eyes closed is a held closure: the lids must meet, so only the balance varies it.
                const double weight = pose == Pose::kEyesClosed ? t.weight : t.weight * intensity * jitter;
                add_term(model, w, t.shape, t.sided, weight, pose == Pose::kEyesClosed ? 0.0 : balance);
            }
            if (pose != Pose::kEyesClosed && o.extra_shape_max > 0)
                add_term(model, w, kExtras[static_cast<std::size_t>(r.index(static_cast<int>(kExtras.size())))], true,
                         r.uniform(0.0, o.extra_shape_max), balance);
        }
        s.pose_weights[pi] = w.cwiseMax(0.0);
    }
    return p;
}

ScanVariation scan_variation(const processing::FaceModel& model, const Person& person, Pose pose, int scan_index,
                             const PersonOptions& o) {
    Random r(derive_seed(derive_seed(person.seed, kTagScan), seed_index(pose) * 1000 + static_cast<std::uint64_t>(scan_index)));
    ScanVariation v;
    v.pose = pose;
    const double intensity = pose == Pose::kEyesClosed ? 1.0 : std::max(0.5, r.normal(1.0, o.scan_intensity_sigma));
    v.expression_weights = person.style.pose_weights[seed_index(pose)] * intensity;
    // Micro-variation: nobody holds a face exactly the same twice; small positive weights on shapes a
    // relaxed face drifts through (mouthClose is left out: alone it opens the lips, the ICT face model's
    // shapes).
    static constexpr std::array<const char*, 8> kMicro{"browInnerUp_L", "browInnerUp_R", "browDown_L", "browDown_R",
                                                       "eyeSquint_L", "eyeSquint_R", "mouthSmile_L", "mouthSmile_R"};
    for (const char* name : kMicro) v.expression_weights(shape_index(model, name)) += std::abs(r.normal(0.0, o.micro_sigma));
    v.expression_weights(shape_index(model, "jawOpen")) += std::abs(r.normal(0.0, o.micro_sigma * 0.5));
    // Head pose: a rotation of up to max degrees about a uniformly random axis through the neck pivot,
    // and a translation uniform in a ball.
    const Eigen::Vector3d axis = Eigen::Vector3d(r.normal(), r.normal(), r.normal()).normalized();
    const double angle = r.uniform(0.0, o.max_head_rotation_deg) * kPi / 180.0;
    Eigen::Vector3d t;
    do { t = Eigen::Vector3d(r.uniform(-1, 1), r.uniform(-1, 1), r.uniform(-1, 1)); } while (t.squaredNorm() > 1.0);
    t *= o.max_head_translation_mm;
    const Eigen::Vector3d c = head_pivot(model);
    v.head_offset = Eigen::Translation3d(c + t) * Eigen::AngleAxisd(angle, axis) * Eigen::Translation3d(-c);
    return v;
}

Positions person_vertices(const processing::FaceModel& model, const Person& person, const Eigen::VectorXd& e) {
    Positions V = model.evaluate(person.identity_weights, Eigen::VectorXd(), kSceneVertices);
    if (e.size() == 0 || e.isZero()) return V;
    if (e.size() > model.expression_count()) throw_error(ErrorCode::kInvalidArgument, "person_vertices: too many expression weights");
    const Eigen::VectorXf ef = e.cast<float>();
    const Eigen::VectorXf d = model.expression_deltas.topRows(3 * kSceneVertices.end).leftCols(ef.size()) * ef;
    const ExpressionStyle& s = person.style;
    const double k = 2.0 * kPi / s.field_wavelength_mm;
    for (Eigen::Index v = 0; v < V.rows(); ++v) {
        const Eigen::Vector3d dv(d(3 * v), d(3 * v + 1), d(3 * v + 2));
        if (dv.squaredNorm() == 0.0) continue;
        const Eigen::Vector3d x = model.neutral.row(v).transpose();
        Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
        for (const FieldMode& m : s.field) A += m.M * std::cos(k * m.wave.dot(x) + m.phase);
        V.row(v) += s.axis_scale.cwiseProduct(A * dv).transpose();
    }
    return V;
}

}  // namespace facestation::sim
