# The VM boots Debian's kernel, /init runs, loopback has a multicast route.
# kernel: linux-6.1
# timeout: 60
note "kernel $(uname -r), $(nproc) cpus"
ip route show | grep -q '^224.0.0.0/4 dev lo' || fail "no multicast route on lo: $(ip route show)"
note "multicast route on lo present"
