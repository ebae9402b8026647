mxr_add_test(test_runtime
  test_nodes.cpp
  test_loader.cpp
  test_graph_parts.cpp
  test_params.cpp
  test_scheduler.cpp
  test_opencv_parallel.cpp
  test_pipeline.cpp
  test_random_graphs.cpp
  LIBS mxr_io mxr_util)
