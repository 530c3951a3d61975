// primo C++ wrapper: header-only RAII classes over the C API of primo.h (C++17).
//
//   primo::Model model("walk.primo.json");          // throws primo::Error with primo's message
//   primo::CrowdParams params;                       // primo_crowd_params_default's values
//   params.characters = 100;
//   primo::Crowd crowd({&model}, params);
//   std::vector<float> locals(crowd.local_transform_floats());
//   crowd.step(1.0 / 60.0);
//   crowd.local_transforms(locals);                  // 7 floats per joint, every character
//
// Handles are move-only and freed by their destructors; every failing call throws
// primo::Error, whose status() is the C API's PrimoStatus.
#ifndef PRIMO_HPP
#define PRIMO_HPP

#if __cplusplus < 201703L
#error "primo.hpp needs C++17 (use primo.h from C or older C++)"
#endif

#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "primo.h"

namespace primo {

// A failed call: primo's message and the C API's status.
class Error : public std::runtime_error {
  public:
    Error(PrimoStatus status, const std::string &message)
        : std::runtime_error(message), status_(status) {}
    PrimoStatus status() const noexcept { return status_; }

  private:
    PrimoStatus status_;
};

namespace detail {
inline std::string last_error() {
    size_t n = primo_last_error(nullptr, 0);
    std::string s(n, '\0');
    if (n > 0) {
        primo_last_error(&s[0], n);
        s.resize(n - 1);
    }
    return s;
}

inline void check(PrimoStatus status) {
    if (status != PRIMO_STATUS_OK) throw Error(status, last_error());
}
}  // namespace detail

// A model file or character set.
class Model {
  public:
    explicit Model(const std::string &path) {
        if (primo_api_version() != PRIMO_API_VERSION) {
            throw Error(PRIMO_STATUS_INVALID_ARGUMENT,
                        "libprimo implements another API version than primo.h");
        }
        detail::check(primo_model_load(path.c_str(), &m_));
    }
    static Model from_bytes(const void *bytes, size_t len) {
        Model m;
        detail::check(primo_model_load_bytes(static_cast<const uint8_t *>(bytes), len, &m.m_));
        return m;
    }
    Model(Model &&o) noexcept : m_(std::exchange(o.m_, nullptr)) {}
    Model &operator=(Model &&o) noexcept {
        std::swap(m_, o.m_);
        return *this;
    }
    Model(const Model &) = delete;
    Model &operator=(const Model &) = delete;
    ~Model() { primo_model_free(m_); }

    const PrimoModel *get() const noexcept { return m_; }
    size_t joint_count() const noexcept { return primo_model_joint_count(m_); }
    size_t pelvis_joint() const noexcept { return primo_model_pelvis_joint(m_); }
    double metres_per_unit() const noexcept { return primo_model_metres_per_unit(m_); }
    size_t style_count() const noexcept { return primo_model_style_count(m_); }
    std::string style_name(size_t style) const {
        size_t needed = 0;
        detail::check(primo_model_style_name(m_, style, nullptr, 0, &needed));
        std::string s(needed, '\0');
        detail::check(primo_model_style_name(m_, style, &s[0], needed, &needed));
        s.resize(needed - 1);
        return s;
    }
    std::string joint_name(size_t joint) const {
        size_t needed = 0;
        detail::check(primo_model_joint_name(m_, joint, nullptr, 0, &needed));
        std::string s(needed, '\0');
        detail::check(primo_model_joint_name(m_, joint, &s[0], needed, &needed));
        s.resize(needed - 1);
        return s;
    }
    size_t find_joint(const std::string &name) const {
        size_t j = 0;
        detail::check(primo_model_find_joint(m_, name.c_str(), &j));
        return j;
    }
    // Each joint's parent, -1 for the root.
    std::vector<int32_t> joint_parents() const {
        std::vector<int32_t> p(joint_count());
        detail::check(primo_model_joint_parents(m_, p.data(), p.size()));
        return p;
    }
    // PRIMO_TRANSFORM_FLOATS per joint: translation (metres), quaternion x y z w.
    std::vector<float> bind_transforms() const {
        std::vector<float> t(PRIMO_TRANSFORM_FLOATS * joint_count());
        detail::check(primo_model_bind_transforms(m_, t.data(), t.size()));
        return t;
    }

  private:
    Model() = default;
    PrimoModel *m_ = nullptr;
};

// primo_crowd_params_default's values, to change before building a crowd.
struct CrowdParams : PrimoCrowdParams {
    CrowdParams() { detail::check(primo_crowd_params_default(this)); }
};

// A crowd of characters playing models.
class Crowd {
  public:
    Crowd(const std::vector<const Model *> &models, const CrowdParams &params) {
        std::vector<const PrimoModel *> handles;
        for (const Model *m : models) handles.push_back(m ? m->get() : nullptr);
        detail::check(primo_crowd_new(handles.data(), handles.size(), &params, &c_));
    }
    Crowd(Crowd &&o) noexcept : c_(std::exchange(o.c_, nullptr)) {}
    Crowd &operator=(Crowd &&o) noexcept {
        std::swap(c_, o.c_);
        return *this;
    }
    Crowd(const Crowd &) = delete;
    Crowd &operator=(const Crowd &) = delete;
    ~Crowd() { primo_crowd_free(c_); }

    PrimoCrowd *get() noexcept { return c_; }
    const PrimoCrowd *get() const noexcept { return c_; }
    size_t size() const noexcept { return primo_crowd_len(c_); }
    size_t joint_start(size_t i) const noexcept { return primo_crowd_joint_start(c_, i); }
    size_t local_transform_floats() const noexcept {
        return PRIMO_TRANSFORM_FLOATS * joint_start(size());
    }
    size_t model_matrix_floats() const noexcept { return PRIMO_MATRIX_FLOATS * joint_start(size()); }
    size_t root_transform_floats() const noexcept { return PRIMO_TRANSFORM_FLOATS * size(); }
    size_t root_motion_floats() const noexcept { return PRIMO_ROOT_MOTION_FLOATS * size(); }
    double time_secs() const noexcept { return primo_crowd_time_secs(c_); }
    double dispersion() const noexcept { return primo_crowd_dispersion(c_); }

    void step(double frame_time_secs) { detail::check(primo_crowd_step(c_, frame_time_secs)); }
    void set_parallel(bool on) { detail::check(primo_crowd_set_parallel(c_, on)); }
    void set_threads(size_t threads) { detail::check(primo_crowd_set_threads(c_, threads)); }
    static PrimoNavParams nav_params() {
        PrimoNavParams p;
        detail::check(primo_nav_params_default(&p));
        return p;
    }
    void set_nav_params(const PrimoNavParams &p) { detail::check(primo_crowd_set_nav_params(c_, &p)); }
    void set_root_motion(PrimoRootMotion mode) {
        detail::check(primo_crowd_set_root_motion(c_, static_cast<uint32_t>(mode)));
    }
    void local_transforms(std::vector<float> &out) {
        detail::check(primo_crowd_local_transforms(c_, out.data(), out.size()));
    }
    void model_matrices(std::vector<float> &out) {
        detail::check(primo_crowd_model_matrices(c_, out.data(), out.size()));
    }
    void root_transforms(std::vector<float> &out) {
        detail::check(primo_crowd_root_transforms(c_, out.data(), out.size()));
    }
    void root_motion(std::vector<float> &out) {
        detail::check(primo_crowd_root_motion(c_, out.data(), out.size()));
    }
    void set_position(size_t i, double x_m, double z_m) {
        detail::check(primo_crowd_set_position(c_, i, x_m, z_m));
    }
    void set_heading(size_t i, double heading_rad) {
        detail::check(primo_crowd_set_heading(c_, i, heading_rad));
    }
    void steer(size_t i, double heading_rad) { detail::check(primo_crowd_steer(c_, i, heading_rad)); }
    void set_cadence(size_t i, double cadence) {
        detail::check(primo_crowd_set_cadence(c_, i, cadence));
    }
    void hold_standing(size_t i, bool hold) {
        detail::check(primo_crowd_hold_standing(c_, i, hold));
    }
    void set_goal(size_t i, double x_m, double z_m) {
        detail::check(primo_crowd_set_goal(c_, i, x_m, z_m));
    }
    // Points as x z pairs, metres.
    void set_path(size_t i, const std::vector<double> &xz_m) {
        if (xz_m.size() % 2 != 0) {
            throw Error(PRIMO_STATUS_INVALID_ARGUMENT,
                        "set_path: xz_m holds x z pairs, got an odd count");
        }
        detail::check(primo_crowd_set_path(c_, i, xz_m.data(), xz_m.size() / 2));
    }
    // Characters come and go: handles stay valid, indices move.
    static PrimoCharacterDesc character_desc() {
        PrimoCharacterDesc d;
        detail::check(primo_character_desc_default(&d));
        return d;
    }
    uint64_t add_character(const PrimoCharacterDesc &desc) {
        uint64_t id = 0;
        detail::check(primo_crowd_add_character(c_, &desc, &id));
        return id;
    }
    std::vector<uint64_t> add_characters(const std::vector<PrimoCharacterDesc> &descs) {
        std::vector<uint64_t> ids(descs.size());
        detail::check(primo_crowd_add_characters(c_, descs.data(), descs.size(), ids.data()));
        return ids;
    }
    void remove_character(uint64_t id) { detail::check(primo_crowd_remove_character(c_, id)); }
    size_t index_of(uint64_t id) const {
        size_t i = 0;
        detail::check(primo_crowd_character_index(c_, id, &i));
        return i;
    }
    uint64_t character_id(size_t i) const noexcept { return primo_crowd_character_id(c_, i); }
    size_t goals_reached() const noexcept { return primo_crowd_goals_reached(c_); }
    void morph_style(size_t i, const std::string &mix, double over_secs) {
        detail::check(primo_crowd_morph_style(c_, i, mix.c_str(), over_secs));
    }
    void apply_events(const std::string &text) {
        detail::check(primo_crowd_apply_events(c_, text.c_str()));
    }
    void command(size_t i, const std::string &name) {
        detail::check(primo_crowd_command(c_, i, name.c_str()));
    }
    PrimoStability stability() const {
        PrimoStability s{};
        detail::check(primo_crowd_stability(c_, &s));
        return s;
    }

  private:
    PrimoCrowd *c_ = nullptr;
};

}  // namespace primo

#endif  // PRIMO_HPP
