# The simulator's suite: people, scanner physics, ground truth, operator, evaluation and the sim CLI.
facestation_test(sim_tests
  person_test.cpp
  scanner_test.cpp
  dataset_test.cpp
  correspondence_eval_test.cpp)
target_link_libraries(sim_tests PRIVATE facestation::sim nlohmann_json::nlohmann_json)
