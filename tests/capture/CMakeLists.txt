facestation_test(capture_tests enrolment_test.cpp)
target_link_libraries(capture_tests PRIVATE facestation::capture)
