// Shared fixtures of the sim suite: the face model (a test fails with the loader's message saying how
// to get the data, FACESTATION_FACEKIT) and one person with their albedo, made once per process.
#pragma once

#include <gtest/gtest.h>

#include "facestation/core/error.h"
#include "facestation/processing/face_model.h"
#include "facestation/sim/albedo.h"
#include "facestation/sim/person.h"

namespace facestation::sim::testing {

inline const processing::FaceModel& model_or_fail() {
    try {
        return processing::default_face_model();
    } catch (const Error& e) {
        ADD_FAILURE() << error_code_name(e.code()) << ": " << e.what();
        throw;
    }
}

struct PersonFixture {
    Person person;
    AlbedoTexture albedo;
};

inline const PersonFixture& person_fixture(std::uint64_t seed) {
    static std::map<std::uint64_t, std::unique_ptr<PersonFixture>> cache;
    auto& slot = cache[seed];
    if (!slot) {
        const auto& model = model_or_fail();
        slot = std::make_unique<PersonFixture>();
        slot->person = make_person(model, seed);
        slot->albedo = paint_albedo(model, slot->person);
    }
    return *slot;
}

}  // namespace facestation::sim::testing
