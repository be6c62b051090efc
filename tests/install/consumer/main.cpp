// Smallest consumer of the installed package: links every library and calls into each.
#include <iostream>

#include "rigs/se3.h"
#include "runtime/context.h"
#include "vo/version.h"

int main() {
  const auto T = flexvo::se3_exp(flexvo::Vec6::Zero());
  std::cout << "flexvo " << flexvo::kVersion << " identity=" << T.matrix().isIdentity() << "\n";
  const auto devices = flexvo::vk::list_devices();
  std::cout << devices.size() << " Vulkan device(s)\n";
  return T.matrix().isIdentity() ? 0 : 1;
}
