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
        if (cd.last != null && cls.equals("compassd.calibration_t")) {
          // The soft-iron fields (calibration_t version 2), as lcm-spy decoded them.
          Class<?> c = cd.last.getClass();
          extra = " soft_iron_source=" + c.getField("soft_iron_source").getByte(cd.last)
              + " soft_iron_coverage=" + c.getField("soft_iron_coverage").getDouble(cd.last)
              + " soft_iron_deviation=" + c.getField("soft_iron_deviation").getDouble(cd.last)
              + " soft_iron_fits=" + c.getField("soft_iron_fits").getLong(cd.last)
              + " soft_iron_adoptions=" + c.getField("soft_iron_adoptions").getLong(cd.last)
              + " soft_iron_fallbacks=" + c.getField("soft_iron_fallbacks").getLong(cd.last)
              + " soft_iron_correction[0][0]="
              + ((double[][]) c.getField("soft_iron_correction").get(cd.last))[0][0];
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
