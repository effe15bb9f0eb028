#pragma once
// Network safety for tests and tools that send multicast: they run only where the only network
// interface is loopback (a private namespace from `unshare -n`), so nothing can leave the machine.
namespace mocap::io {

/// True when /proc/net/dev lists no interface but "lo".
bool OnlyLoopbackInterfaces();

}  // namespace mocap::io
