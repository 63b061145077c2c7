#pragma once
// Mathematical constants shared by every room (self-contained: tests/tools/check_rooms.py
// lets any room include it).

namespace dem {

inline constexpr double kPi = 3.14159265358979323846;

}  // namespace dem
