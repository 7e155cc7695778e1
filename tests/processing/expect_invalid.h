// A test helper for readers and parsers: the call must throw Error(kInvalidArgument) saying `needle`.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "facestation/core/error.h"

namespace facestation::testing {

// Expects Error(kInvalidArgument) whose message contains `needle`.
template <typename F>
void expect_invalid(F&& f, const std::string& needle) {
    try {
        f();
        ADD_FAILURE() << "no error; expected one mentioning '" << needle << "'";
    } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument) << e.what();
        EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << "message: " << e.what();
    }
}

}  // namespace facestation::testing
