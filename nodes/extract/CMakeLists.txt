add_library(mxr_extract STATIC
  colour.cpp
  foreground.cpp
  register.cpp
  shadow.cpp
)
# mxr_io: files are decoded with its checks (read_image), never by a bare cv::imread.
target_link_libraries(mxr_extract PUBLIC mxr_types mxr_io opencv_video)
