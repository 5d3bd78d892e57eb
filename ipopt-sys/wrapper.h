#include <coin/IpStdCInterface.h>
#include <coin/HSLLoader.h>
