# The harness's own check: a guest kernel that dies is a failure that names
# the panic, never a pass. The scenario crashes the kernel on purpose
# (sysrq 'c' panics), so /init never prints a verdict; CTest passes this test
# only when vm_harness.py reports "NO VERDICT" (exit 1) with the panic line.
# kernel: linux-6.1
# timeout: 60
note "crashing the kernel on purpose (sysrq c)"
echo c > /proc/sysrq-trigger
sleep 10
note "still alive 10 s after the sysrq crash: the harness test cannot work"
