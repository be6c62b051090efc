# Builds the embedding example against an installed flexvo: cmake -DCMAKE_PREFIX_PATH=<prefix>.
cmake_minimum_required(VERSION 3.25)
project(flexvo_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(flexvo REQUIRED)
add_executable(flexvo_example minimal_odometry.cpp)
target_link_libraries(flexvo_example PRIVATE flexvo::flexvo flexvo::io)
# A source of the embedding program's own (here a list of images) fed to the odometry.
add_executable(flexvo_custom_source custom_source.cpp)
# It reads its images with OpenCV's imgcodecs, which flexvo itself does not link.
find_package(OpenCV REQUIRED COMPONENTS imgcodecs)
target_link_libraries(flexvo_custom_source PRIVATE flexvo::flexvo flexvo::io opencv_imgcodecs)
