// compass-spy --check: verifies, without a display, that lcm-spy will decode
// every compassd message type. lcm-spy finds types by scanning the class path
// (lcm.spy.LCMTypeDatabase) and matching the 8-byte fingerprint each message
// starts with; this program asks that same database for each compassd type's
// fingerprint and prints one line per type:
//   compassd.heading_t 0x... decoded by lcm-spy
// Exit status 0 when all are found, 1 otherwise.
package compassd.spy;

import lcm.spy.LCMTypeDatabase;

public class CheckTypes {
  public static void main(String[] args) throws Exception {
    String[] names = {"heading_t", "calibration_t", "status_t", "raw_t", "command_t"};
    LCMTypeDatabase database = new LCMTypeDatabase();
    int missing = 0;
    for (String name : names) {
      Class<?> type = Class.forName("compassd." + name);
      long fingerprint = type.getField("LCM_FINGERPRINT").getLong(null);
      Class<?> found = database.getClassByFingerprint(fingerprint);
      boolean ok = found != null && found.getName().equals(type.getName());
      System.out.printf("compassd.%s 0x%016x %s%n", name, fingerprint,
                        ok ? "decoded by lcm-spy" : "NOT FOUND by lcm-spy's type scan");
      if (!ok) missing++;
    }
    System.exit(missing == 0 ? 0 : 1);
  }
}
