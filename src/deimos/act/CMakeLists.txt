# The robot alone: base and arm motion planning (OMPL), the executor of a world's task with a
# skill model, evaluation trials.
deimos_add_library(act
  SOURCES planning.cc executor.cc executor_base_poses.cc executor_stages.cc executor_posture.cc evaluation.cc condition_evaluation.cc world_evaluation.cc
  DEPS deimos::learn deimos::session deimos::sim
  PRIVATE_DEPS ompl::ompl nlohmann_json::nlohmann_json)

deimos_add_test(act_test DEPS deimos::act deimos::testing_alloc)
deimos_add_test(evaluation_test DEPS deimos::act)
deimos_add_test(planning_test DEPS deimos::act)
