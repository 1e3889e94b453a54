// Runs the real lcm-spy (lcm.spy.Spy, with its window, under Xvfb in the
// tests) on a URL for a few seconds, then reads lcm-spy's own channel table
// by reflection and prints, per channel, the class lcm-spy decoded it with,
// the count received, decode errors, and (for heading_t) the last decoded
// heading. Exit 0 when COMPASS_HEADING, COMPASS_CALIBRATION and
// COMPASS_STATUS were all decoded with compassd's classes and no errors.
//   java -cp <compass-spy class path>:<this> compassd.spy.SpyProbe URL SECONDS
package compassd.spy;

import java.lang.reflect.Field;
import java.util.HashMap;
import java.util.Map;

import lcm.spy.ChannelData;
import lcm.spy.Spy;

public class SpyProbe {
  public static void main(String[] args) throws Exception {
    String url = args[0];
    long seconds = Long.parseLong(args[1]);
    Spy spy = new Spy(url);
    Thread.sleep(seconds * 1000);
    Field field = Spy.class.getDeclaredField("channelMap");
    field.setAccessible(true);
    @SuppressWarnings("unchecked")
    HashMap<String, ChannelData> channels = (HashMap<String, ChannelData>) field.get(spy);
    Map<String, String> expected = new HashMap<>();
    expected.put("COMPASS_HEADING", "compassd.heading_t");
    expected.put("COMPASS_CALIBRATION", "compassd.calibration_t");
    expected.put("COMPASS_STATUS", "compassd.status_t");
    int bad = 0;
    synchronized (spy) {
      for (Map.Entry<String, String> e : expected.entrySet()) {
        ChannelData cd = channels.get(e.getKey());
        if (cd == null) {
          System.out.println(e.getKey() + " not seen by lcm-spy");
          bad++;
          continue;
        }
        String cls = cd.cls == null ? "null" : cd.cls.getName();
        String extra = "";
        if (cd.last != null && cls.equals("compassd.heading_t")) {
          extra = " last magnetic_heading_deg="
              + cd.last.getClass().getField("magnetic_heading_deg").getDouble(cd.last);
        }
        System.out.println(e.getKey() + " class=" + cls + " received=" + cd.nreceived
                           + " errors=" + cd.nerrors + extra);
        if (!cls.equals(e.getValue()) || cd.nerrors != 0 || cd.nreceived == 0 || cd.last == null) {
          bad++;
        }
      }
    }
    System.exit(bad == 0 ? 0 : 1);
  }
}
