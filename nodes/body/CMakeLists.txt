add_library(mxr_body STATIC
  register.cpp
)
target_link_libraries(mxr_body PUBLIC mxr_types)
