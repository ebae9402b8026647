add_library(mxr_body STATIC
  bounding.cpp
  register.cpp
  sphere.cpp
)
target_link_libraries(mxr_body PUBLIC mxr_types)
