// Access to the face model for tests: a test that needs it fails (never skips) with the loader's
// message, which says how to get the data.
#pragma once

#include <gtest/gtest.h>

#include "facestation/core/error.h"
#include "facestation/processing/face_model.h"

namespace facestation::testing {

inline const processing::FaceModel* face_model_or_fail() {
    try {
        return &processing::default_face_model();
    } catch (const Error& e) {
        ADD_FAILURE() << "face model needed: " << e.what();
        return nullptr;
    }
}

}  // namespace facestation::testing

#define FACESTATION_REQUIRE_MODEL(var)                                   \
    const auto* var##_ptr = ::facestation::testing::face_model_or_fail(); \
    if (!var##_ptr) return;                                               \
    [[maybe_unused]] const auto& var = *var##_ptr
