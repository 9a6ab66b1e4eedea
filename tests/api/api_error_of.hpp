#pragma once
// The ApiError a call throws, for tests that check its code and path; a test failure (and a
// placeholder error) when it throws none.

#include "cast/api/api_error.hpp"

#include <gtest/gtest.h>

namespace cast::testing {

template <typename F>
api::ApiError apiErrorOf(F&& f) {
  try {
    f();
  } catch (const api::ApiError& e) {
    return e;
  }
  ADD_FAILURE() << "expected an ApiError";
  return api::ApiError(api::ErrorCode::kPlanningFailed, "", "");
}

}  // namespace cast::testing
