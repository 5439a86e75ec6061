# A project outside the tree that uses the installed library, as a user's would.
cmake_minimum_required(VERSION 3.20)
project(sixpole_consumer LANGUAGES C)
find_package(sixpole 0.1 REQUIRED)
add_executable(consumer consumer.c)
target_link_libraries(consumer PRIVATE sixpole::sixpole)
add_executable(consumer_float consumer.c)
target_link_libraries(consumer_float PRIVATE sixpole::sixpole_float)
