# Checks the motion generator against real kernel drivers, without compassd:
# gen_motion.py's register bytes for mag3110 (mounted rotated 90° about Z)
# and mxc4005 are written to i2c-stub, read back through the drivers' sysfs
# (raw × scale), mapped to the device frame, the hard-iron offset removed,
# and the tilt-compensated heading computed here must equal the generator's
# truth within 1°. When a compassd scenario fails, this one tells whether
# the test's physics or compassd is wrong.
# kernel: linux-6.1
# modules: i2c-stub i2c-dev mag3110 mxc4005
# prepare: gen_motion.py --mag mag3110 --accel mxc4005 --mag-mount 0,1,0,-1,0,0,0,0,1 --steps 300 --turns 3
# timeout: 120
mag3110_mxc4005_setup
ACC=$IIO
ms=$(cat $MAG/in_magn_scale)
as=$(cat $ACC/in_accel_scale)
note "scales: magn $ms gauss/count, accel $as m/s²/count"
n=0 worst=0
grep -v '^#' /scenario/prepared.txt | awk 'NR % 23 == 1' > /tmp/steps
while read -r phase h m0 m1 m2 m3 m4 m5 a0 a1 a2 a3 a4 a5; do
  i2cset -f -y "$STUB_BUS" 0x0e 0x01 $m0 $m1 $m2 $m3 $m4 $m5 i
  i2cset -f -y "$STUB_BUS" 0x15 0x03 $a0 $a1 $a2 $a3 $a4 $a5 i
  raw=$(cat $MAG/in_magn_x_raw $MAG/in_magn_y_raw $MAG/in_magn_z_raw \
            $ACC/in_accel_x_raw $ACC/in_accel_y_raw $ACC/in_accel_z_raw | tr '\n' ' ')
  got=$(echo "$raw" | awk -v ms="$ms" -v as="$as" '{
      # sensor -> device: rows of mag_mount_matrix [[0,1,0],[-1,0,0],[0,0,1]]
      mx = $2 * ms * 100 - 25; my = -$1 * ms * 100 + 40; mz = $3 * ms * 100 - 15
      ax = $4 * as; ay = $5 * as; az = $6 * as
      n = sqrt(ax * ax + ay * ay + az * az); ux = ax / n; uy = ay / n; uz = az / n
      # east = m x up, north = up x east; heading of +Y = atan2(east_y, north_y)
      ex = my * uz - mz * uy; ey = mz * ux - mx * uz; ez = mx * uy - my * ux
      ny = uz * ex - ux * ez
      h = atan2(ey, ny) * 180 / 3.14159265358979; if (h < 0) h += 360
      printf "%.2f\n", h }')
  err=$(angle_diff "$got" "$h")
  num_le "$err" 1.0 || fail "step $n: truth $h°, heading from the drivers' readings $got° (error $err°; raw $raw)"
  num_le "$err" "$worst" || worst=$err
  n=$((n + 1))
done < /tmp/steps
[ "$n" -ge 10 ] || fail "only $n steps checked"
note "$n steps: heading from the kernel drivers' readings within ${worst}° of the generator's truth"
