// The visitor of several lambdas for std::visit: std::visit(Overloaded{[](const A&) {…}, [](const B&) {…}}, v).
#pragma once

namespace hmd::core {

template <class... Ts>
struct Overloaded : Ts... {
  using Ts::operator()...;
};
// Spelled out for compilers without C++20's aggregate deduction (clang 14, the fuzz build's).
template <class... Ts>
Overloaded(Ts...) -> Overloaded<Ts...>;

}  // namespace hmd::core
