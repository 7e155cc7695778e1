// The landmark -> ICT vertex table, checked against the base face's names at first use.
#include "facestation/sim/ict_landmarks.h"

#include <string_view>

#include "facestation/core/error.h"
#include "facestation/processing/base_face.h"

namespace facestation::sim {

namespace {
struct Entry {
    std::string_view name;
    int ict_vertex;
};
// Multi-PIE numbers in comments where the vertex is one of the model's 68 landmark vertices.
constexpr Entry kTable[48] = {
    {"chin", 966},                  // MP 8
    {"jaw_chin_l", 4390},           // MP 10
    {"jaw_angle_l", 3877},  {"jaw_l", 3871},        {"cheek_outer_l", 3865}, {"temple_l", 2554},
    {"forehead_l", 2588},   {"forehead_centre", 976}, {"forehead_r", 347},  {"temple_r", 313},
    {"cheek_outer_r", 1658}, {"jaw_r", 1664},       {"jaw_angle_r", 1670},
    {"jaw_chin_r", 2199},           // MP 6
    {"lip_inner_corner_r", 5702},   // MP 60
    {"lip_inner_upper_r", 5711},    // MP 61
    {"lip_inner_upper_mid", 5533},  // MP 62
    {"lip_inner_upper_l", 6216},    // MP 63
    {"lip_inner_corner_l", 6207},   // MP 64
    {"lip_inner_lower_l", 6470},    // MP 65
    {"lip_inner_lower_mid", 5517},  // MP 66
    {"lip_inner_lower_r", 5966},    // MP 67
    {"brow_outer_r", 268},          // MP 17
    {"brow_middle_r", 1914},        // MP 19
    {"brow_inner_r", 1401},         // MP 21
    {"brow_inner_l", 3615},         // MP 22
    {"brow_middle_l", 4114},        // MP 24
    {"brow_outer_l", 2509},         // MP 26
    {"eye_outer_corner_r", 1507},   // MP 36
    {"eye_upper_lid_r", 1542},      // MP 37
    {"eye_inner_corner_r", 1528},   // MP 39
    {"eye_lower_lid_r", 1511},      // MP 41
    {"eye_inner_corner_l", 3742},   // MP 42
    {"eye_upper_lid_l", 3756},      // MP 44
    {"eye_outer_corner_l", 3721},   // MP 45
    {"eye_lower_lid_l", 3725},      // MP 46
    {"nose_bridge", 978},           // MP 27
    {"nose_tip", 4857},             // MP 30
    {"nose_ala_r", 1140},           // MP 31
    {"subnasale", 1147},            // MP 33
    {"nose_ala_l", 3360},           // MP 35
    {"cheek_r", 2217},      {"cheek_l", 4408},
    {"lip_outer_upper_r", 5695},    // MP 49
    {"lip_outer_upper_l", 6200},    // MP 53
    {"lip_outer_lower_l", 6346},    // MP 55
    {"lip_outer_lower_r", 5841},    // MP 59
    {"lip_outer_lower_mid", 5518},  // MP 57
};

std::array<int, 48> build() {
    const auto& face = processing::base_face();
    std::array<int, 48> ids{};
    for (int i = 0; i < 48; ++i) {
        if (face.landmarks[static_cast<std::size_t>(i)].name != kTable[i].name)
            throw_error(ErrorCode::kInternal, "sim landmark table disagrees with the base face at " + std::to_string(i));
        ids[static_cast<std::size_t>(i)] = kTable[i].ict_vertex;
    }
    return ids;
}
}  // namespace

const std::array<int, 48>& ict_landmark_vertices() {
    static const std::array<int, 48> ids = build();
    return ids;
}

Positions true_landmarks(const Positions& ict_vertices) {
    const auto& ids = ict_landmark_vertices();
    Positions out(48, 3);
    for (int i = 0; i < 48; ++i) out.row(i) = ict_vertices.row(ids[static_cast<std::size_t>(i)]);
    return out;
}

}  // namespace facestation::sim
